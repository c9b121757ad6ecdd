// Placeholder replaced by the kinematics benchmark (FK, Jacobian, IK vs KDL).
#include <benchmark/benchmark.h>
BENCHMARK_MAIN();
