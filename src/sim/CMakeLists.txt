rallies_module(sim DEPS rallies::physics PRIVATE_DEPS yaml-cpp fmt::fmt)
