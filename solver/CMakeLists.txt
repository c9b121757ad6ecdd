pointcal_library(solver DEPS pointcal::kinematics pointcal::records Ceres::ceres)
