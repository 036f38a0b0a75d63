# 3D ball state: EKF over the flight model, LM initialisation (Ceres), bounce and plane predictions.
rallies_module(track DEPS rallies::physics PRIVATE_DEPS Ceres::ceres)
