pointcal_library(solver DEPS pointcal::kinematics pointcal::servo Ceres::ceres)
