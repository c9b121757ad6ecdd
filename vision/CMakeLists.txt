# opencv_aruco is the second tag detector (cross-checks and the benchmark's peer).
pointcal_library(vision DEPS pointcal::kinematics ${OpenCV_LIBS} opencv_aruco apriltag::apriltag Ceres::ceres)
