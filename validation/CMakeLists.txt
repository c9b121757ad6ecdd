# The statistical checks of the calibration (docs/ARCHITECTURE.md §3): the
# Monte Carlo of the reported sigma and the records aligned on the
# simulator's truth, for `pointcal montecarlo`, the tests and the benchmarks.
pointcal_library(validation DEPS pointcal::kinematics pointcal::records pointcal::solver pointcal::servo
                 pointcal::datasets pointcal::sim)
