# ABB IRB 120-3/0.58, standard DH (CONTRACT.md §2).
# Link lengths from ABB's product specification (3HAC035960-001): 290 mm base
# height, 270 mm upper arm, 70 mm elbow offset, 302 mm forearm, 72 mm flange.
# theta_offset -pi/2 on joint 2 makes every joint turn the way the controller
# counts: at q = 0 the flange is at (374, 0, 630) mm with its z axis along
# base +x and its x axis along base -z (ABB's tool0), hence T_linkN_flange = Rz(pi).
# Joint limits from the data sheet: ±165°, ±110°, -90°..+70°, ±160°, ±120°, ±400°.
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
