# The data of a calibration (records, readings, noise, faults, camera frames):
# below the solver and the servo, so the solver needs neither servo nor vision.
pointcal_library(records DEPS Eigen3::Eigen)
