# Lab A's event-sensor ranges as they were when the shipped detector's data were simulated
# (models/README.md): contrast thresholds 0.3 to 0.55, since raised to 0.4 to 0.7 for the event
# rates of the paper's Table I (docs/simulation.md). scripts/detector-data and
# scripts/light-study pass it (rallies simulate --sensor-ranges) for every lab A set, so that they
# make the same data; keys left out keep lab A's ranges.
contrast: [0.3, 0.55]
