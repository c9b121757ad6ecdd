pointcal_library(kinematics DEPS Eigen3::Eigen)
