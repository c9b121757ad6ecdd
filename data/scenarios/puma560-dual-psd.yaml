# A PUMA 560 in modified DH (data/robots/puma560-mdh.yaml), with the default cell's wrist laser, camera and
# dual-PSD V fixture (data/fixtures/dual-psd.yaml), here 500 mm out and 400 mm below the shoulder, turned 0.25 rad.
# view_joints: the inverse kinematics of the flange that puts the camera
# 320 mm straight above the fixture's origin, looking down.
# A second robot for the end-to-end tests (tests/test_app_other_robots.cpp):
# nothing in the pipeline knows which robot it is.
format: pointcal-scenario
version: 1
robot:
  name: Unimation PUMA 560 (modified DH)
  convention: mdh
  joints:
    - {alpha: 0.0,                 a: 0.0,   d: 0.0,   theta_offset: 0.0, min: -2.792526803190927, max: 2.792526803190927}
    - {alpha: -1.5707963267948966, a: 0.0,   d: 243.5, theta_offset: 0.0, min: -3.9269908169872414, max: 0.7853981633974483}
    - {alpha: 0.0,                 a: 431.8, d: -93.4, theta_offset: 0.0, min: -0.7853981633974483, max: 3.9269908169872414}
    - {alpha: 1.5707963267948966,  a: -20.3, d: 433.1, theta_offset: 0.0, min: -1.9198621771937625, max: 2.9670597283903604}
    - {alpha: -1.5707963267948966, a: 0.0,   d: 0.0,   theta_offset: 0.0, min: -1.7453292519943295, max: 1.7453292519943295}
    - {alpha: 1.5707963267948966,  a: 0.0,   d: 0.0,   theta_offset: 0.0, min: -4.642575810304916, max: 4.642575810304916}
laser:
  origin: [0.0, 40.0, 30.0]
  direction: [0.0, 0.0, 1.0]
  tolerance: {position_mm: 1.0, angle_rad: 0.0175}
camera:
  width: 1280
  height: 1024
  fx: 1100.0
  fy: 1100.0
  cx: 639.5
  cy: 511.5
  distortion: [-0.08, 0.05, 0.0002, -0.0003, 0.0]
  # 85 mm beside the laser, tipped 0.4 rad toward it so the spot stays in view.
  T_flange_camera: {translation: [0.0, -45.0, 25.0], quat_wxyz: [0.9800665778412416, -0.19866933079506122, 0.0, 0.0]}
fixture:
  name: dual-PSD V fixture
  psds:
    - id: PSD1
      T_fixture_psd: {translation: [-40.0, 0.0, 20.0], quat_wxyz: [0.9238795325112867, 0.0, 0.3826834323650898, 0.0]}
      active_size: [10.0, 10.0]
      reflectance: 0.3
      tolerance: {position_mm: 0.1, angle_rad: 0.005}
    - id: PSD2
      T_fixture_psd: {translation: [40.0, 0.0, 20.0], quat_wxyz: [0.9238795325112867, 0.0, -0.3826834323650898, 0.0]}
      active_size: [10.0, 10.0]
      reflectance: 0.3
      tolerance: {position_mm: 0.1, angle_rad: 0.005}
  tags:
    - {id: 0, family: tag36h11, size: 24.0, T_fixture_tag: {translation: [-80.0, -50.0, 0.0], quat_wxyz: [1, 0, 0, 0]}}
    - {id: 1, family: tag36h11, size: 24.0, T_fixture_tag: {translation: [80.0, -50.0, 0.0], quat_wxyz: [1, 0, 0, 0]}}
    - {id: 2, family: tag36h11, size: 24.0, T_fixture_tag: {translation: [80.0, 50.0, 0.0], quat_wxyz: [1, 0, 0, 0]}}
    - {id: 3, family: tag36h11, size: 24.0, T_fixture_tag: {translation: [-80.0, 50.0, 0.0], quat_wxyz: [1, 0, 0, 0]}}
  targets:
    - {id: A, chain: [PSD1, PSD2]}
    - {id: B, chain: [PSD2, PSD1]}
    - {id: P, chain: [PSD1]}
noise: {joint_rad: 1.0e-5, psd_mm: 0.002}
truth:
  joint_offsets: [0.002, -0.003, 0.0025, -0.004, 0.003, -0.0035]
  T_base_fixture: {translation: [500.0, 100.0, -400.0], quat_wxyz: [0.9921956828346561, 0.0019843940115287, 0.00024934930053751084, 0.12467448403584405]}
  # The real mount: 0.92 mm and 0.77 deg off the nominal.
  laser: {origin: [0.7, 40.6, 30.0], direction: [0.009999095122835224, -0.008999185610551701, 0.9999095122835223]}
  # The real hand-eye: about 1 mm and 0.9 deg off the nominal.
  T_flange_camera: {translation: [0.8, -44.4, 25.5], quat_wxyz: [0.9812261042965627, -0.1927824747014389, -0.005396797991453917, 0.0010603143023820243]}
  # truth.psds absent: the PSDs are as drawn, except for the manufacturing error
  # that sim: below asks for.
session:
  view_joints: [[-0.20608819, -0.82448977, 3.5688615, 0.72551239, 0.61196777, 2.2904907]]
  poses_per_target: {A: 12, B: 12, P: 8}
seed: 1
# Each PSD's real electrical centre and normal: a drawn manufacturing error
# (uniform up to 0.1 mm and 0.5 deg), inside the fixture's declared tolerance.
sim: {psd_centre_error_mm: 0.1, psd_tilt_error_rad: 0.008726646259971648}
