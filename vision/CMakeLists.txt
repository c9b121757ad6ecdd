pointcal_library(vision DEPS pointcal::kinematics ${OpenCV_LIBS} apriltag::apriltag)
