pointcal_library(datasets DEPS pointcal::kinematics yaml-cpp)
