# Metrics and experiments: comparisons of simulated data with the real sets, later the results
# section's evaluations.
rallies_module(eval DEPS rallies::sim rallies::viz rallies::io rallies::label rallies::track
                        rallies::detect)
