# liburdfdom (Debian liburdfdom-dev) parses the URDF form of the robot section (CONTRACT.md §2b).
find_package(PkgConfig REQUIRED)
pkg_check_modules(URDFDOM REQUIRED IMPORTED_TARGET urdfdom)
pointcal_library(datasets DEPS pointcal::kinematics pointcal::records pointcal::vision yaml-cpp PkgConfig::URDFDOM)
