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
