rallies_module(core DEPS Eigen3::Eigen yaml-cpp PRIVATE_DEPS fmt::fmt)
