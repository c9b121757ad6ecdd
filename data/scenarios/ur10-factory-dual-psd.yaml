# A UR10 whose links are not as drawn: the simulated arm is the DH table of a
# real UR10's factory calibration (the deltas of d, a, theta and alpha that
# Universal Robots' ROS driver tests with: ur_calibration/test/
# calibration_test.cpp, first set, Apache-2.0, (c) 2019 FZI Forschungszentrum
# Informatik; numbers only, converted to mm), while the pipeline is told the
# ideal UR10 (Universal Robots' published DH). Joint offsets alone cannot
# explain such an arm (`calibrate` rejects them); `calibrate --model full`
# estimates the origin errors as well (docs/FULL_MODEL.md). Otherwise the
# cell of ur5-dual-psd.yaml: the same laser, camera and fixture.
format: pointcal-scenario
version: 1
robot:
  name: Universal Robots UR10
  convention: dh
  joints:
    - {d: 127.3, a: 0, alpha: 1.5707963267948966, theta_offset: 0.0, min: -6.283185307179586, max: 6.283185307179586}
    - {d: 0, a: -612, alpha: 0, theta_offset: 0.0, min: -6.283185307179586, max: 6.283185307179586}
    - {d: 0, a: -572.3, alpha: 0, theta_offset: 0.0, min: -6.283185307179586, max: 6.283185307179586}
    - {d: 163.941, a: 0, alpha: 1.5707963267948966, theta_offset: 0.0, min: -6.283185307179586, max: 6.283185307179586}
    - {d: 115.7, a: 0, alpha: -1.5707963267948966, theta_offset: 0.0, min: -6.283185307179586, max: 6.283185307179586}
    - {d: 92.2, a: 0, alpha: 0, theta_offset: 0.0, min: -6.283185307179586, max: 6.283185307179586}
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
  # The theta deltas of the stored table: true angle = reading + these.
  joint_offsets: [-7.290070070824746e-05, -0.01713897289704999, -0.03707159413492756, 0.054279462160583214, 1.488984257025741e-07, 1.551499479707493e-05]
  # The stored d, a and alpha: the metre-sized d deltas of joints 2-4 slide
  # along their near-parallel axes and cancel; at the flange the real arm is
  # 4 mm (up to 8 mm) from the ideal table.
  robot:
    name: UR10 as its factory calibration stores it
    convention: dh
    joints:
      - {d: 127.95609212979852, a: 0.04631137683493568, alpha: 1.571008314658766, theta_offset: 0.0, min: -6.283185307179586, max: 6.283185307179586}
      - {d: 1444.216237628479, a: -612.1256831533186, alpha: -0.0072553625957652995, theta_offset: 0.0, min: -6.283185307179586, max: 6.283185307179586}
      - {d: 854.147723854608, a: -570.4378341883854, alpha: -0.013483226769541364, theta_offset: 0.0, min: -6.283185307179586, max: 6.283185307179586}
      - {d: -2135.0015877563706, a: 0.09918593870679265, alpha: 1.5721459088176295, theta_offset: 0.0, min: -6.283185307179586, max: 6.283185307179586}
      - {d: 115.68426501313164, a: 0.004215462720453189, alpha: -1.5720594629585765, theta_offset: 0.0, min: -6.283185307179586, max: 6.283185307179586}
      - {d: 92.21907243559072, a: 0, alpha: 0, theta_offset: 0.0, min: -6.283185307179586, max: 6.283185307179586}
  T_base_fixture: {translation: [700.0, -300.0, 0.0], quat_wxyz: [0.9887710779360422, 0.0, 0.0, 0.1494381324735992]}
  # The real mount: 0.92 mm and 0.77 deg off the nominal.
  laser: {origin: [0.7, 40.6, 30.0], direction: [0.009999095122835224, -0.008999185610551701, 0.9999095122835223]}
  # The real hand-eye: about 1 mm and 0.9 deg off the nominal.
  T_flange_camera: {translation: [0.8, -44.4, 25.5], quat_wxyz: [0.9812261042965627, -0.1927824747014389, -0.005396797991453917, 0.0010603143023820243]}
  # truth.psds absent: the PSDs are as drawn, except for the manufacturing error
  # that sim: below asks for.
session:
  # Poses chosen for the full model (origin errors too), not the offsets alone.
  model: full
  view_joints: [[2.564607, 0.293011, -1.816801, -0.047007, -1.570796, -2.147782]]
  poses_per_target: {A: 12, B: 12, P: 8}
seed: 1
# Each PSD's real electrical centre and normal: a drawn manufacturing error
# (uniform up to 0.1 mm and 0.5 deg), inside the fixture's declared tolerance.
sim: {psd_centre_error_mm: 0.1, psd_tilt_error_rad: 0.008726646259971648}
