pointcal_library(datasets DEPS pointcal::kinematics pointcal::vision pointcal::servo yaml-cpp)
