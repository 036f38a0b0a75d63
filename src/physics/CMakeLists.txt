rallies_module(physics DEPS rallies::core rallies::io PRIVATE_DEPS Ceres::ceres yaml-cpp fmt::fmt)
