pointcal_library(servo DEPS pointcal::kinematics pointcal::vision)
