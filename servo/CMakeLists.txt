pointcal_library(servo DEPS pointcal::kinematics pointcal::records pointcal::vision pointcal::solver)
