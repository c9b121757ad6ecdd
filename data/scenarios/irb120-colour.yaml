# The default cell (irb120-dual-psd.yaml) seen by a colour camera
# (data/scenarios/README.md, "Colour frames"): a red 650 nm laser (named in
# the laser section), a mid-grey anodised plate, two over-exposed lamps and
# three specular glints in view. `pointcal simulate` on it runs the colour
# path end to end: tags on the frames' grey, the spot in their red chroma.
# Fewer poses than the default, for the end-to-end test.
format: pointcal-scenario
version: 1
robot:
  name: ABB IRB 120
  convention: dh
  joints:
    - {d: 290.0, a: 0.0,   alpha: -1.5707963267948966, theta_offset: 0.0,                 min: -2.8797932657906435, max: 2.8797932657906435}
    - {d: 0.0,   a: 270.0, alpha: 0.0,                 theta_offset: -1.5707963267948966, min: -1.9198621771937625, max: 1.9198621771937625}
    - {d: 0.0,   a: 70.0,  alpha: -1.5707963267948966, theta_offset: 0.0,                 min: -1.5707963267948966, max: 1.2217304763960306}
    - {d: 302.0, a: 0.0,   alpha: 1.5707963267948966,  theta_offset: 0.0,                 min: -2.792526803190927,  max: 2.792526803190927}
    - {d: 0.0,   a: 0.0,   alpha: -1.5707963267948966, theta_offset: 0.0,                 min: -2.0943951023931953, max: 2.0943951023931953}
    - {d: 72.0,  a: 0.0,   alpha: 0.0,                 theta_offset: 0.0,                 min: -6.981317007977318,  max: 6.981317007977318}
  T_base_link0: {translation: [0, 0, 0], quat_wxyz: [1, 0, 0, 0]}
  T_linkN_flange: {translation: [0, 0, 0], quat_wxyz: [0, 0, 0, 1]}
laser:
  origin: [0.0, 40.0, 30.0]
  direction: [0.0, 0.0, 1.0]
  tolerance: {position_mm: 1.0, angle_rad: 0.0175}
  colour: red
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
  T_base_fixture: {translation: [390.0, 30.0, 60.0], quat_wxyz: [0.9921956828346561, 0.0019843940115287, 0.00024934930053751084, 0.12467448403584405]}
  # The real mount: 0.92 mm and 0.77 deg off the nominal.
  laser: {origin: [0.7, 40.6, 30.0], direction: [0.009999095122835224, -0.008999185610551701, 0.9999095122835223]}
  # The real hand-eye: about 1 mm and 0.9 deg off the nominal.
  T_flange_camera: {translation: [0.8, -44.4, 25.5], quat_wxyz: [0.9812261042965627, -0.1927824747014389, -0.005396797991453917, 0.0010603143023820243]}
  # truth.psds absent: each PSD gets a drawn manufacturing error (sim.psd_centre_error_mm, sim.psd_tilt_error_rad).
session:
  view_joints: [[0.0331901, 0.0836024, 0.497384, 0.148173, 0.603374, -1.89326]]
  # The protocol of docs/PROTOCOLS.md: few line poses, many point-only (P)
  # poses with beams up to 0.6 rad off vertical from up to 400 mm away (the
  # spread of joints 1 and 2 over the poses is what determines delta_2, delta_3).
  # 50 um centring (the fine servo's default) is enough: the solver uses the
  # readings wherever they are, and it halves the session against 5 um,
  # which buys 16 more P poses (docs/PROTOCOLS.md, "Default").
  poses_per_target: {A: 3, B: 3, P: 14}
  cone_range_rad: [0.15, 0.6]
  distance_range_mm: [100, 400]
seed: 1
sim:
  image:
    colour: true
    plate_rgb: [0.50, 0.50, 0.54]   # times plate_albedo 0.92: a mid-grey anodised plate
    spot_peak_grey: 400             # over-exposed: the spot's red clips, its core turns white
    lamps:
      - {centre_px: [70, 60], radius_px: 18, grey: 900}
      - {centre_px: [1215, 965], radius_px: 10, grey: 700}
    glints:
      - {centre_px: [300, 880], sigma_px: 1.5, peak_grey: 350}
      - {centre_px: [1010, 140], sigma_px: 2.0, peak_grey: 250}
      - {centre_px: [640, 990], sigma_px: 1.2, peak_grey: 400}
