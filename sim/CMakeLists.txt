# The simulated world behind servo's device interfaces (docs/ARCHITECTURE.md §3): true
# robot, optics, PSD noise, rendered camera images, configured by a scenario.
pointcal_library(sim DEPS pointcal::kinematics pointcal::vision pointcal::servo pointcal::datasets
                 ${OpenCV_LIBS} apriltag::apriltag)
