# Franka Emika Panda, modified DH (Craig; CONTRACT.md §2, convention mdh),
# from Franka's published kinematics (a, d, alpha per joint; lengths mm):
#   joint 1: d 333;  2: alpha -pi/2;  3: d 316, alpha pi/2;  4: a 82.5, alpha pi/2;
#   5: a -82.5, d 384, alpha -pi/2;  6: alpha pi/2;  7: a 88, alpha pi/2.
# T_linkN_flange carries the fixed joints of /work/shared/real/mukca/urdf/panda.urdf
# (MUKCa's nominal model) from link 7 to `ball_link`, the centre of the 30 mm ball:
#   panda_joint8 Tz(107) * panda_hand_joint Rz(-pi/4) * panda_hand_tcp_joint Tz(103.4)
#   * ball_joint T(0.07773732, -0.04214023, 30.12829791)
# so the "flange" of this table is the ball centre, with the frame of ball_link.
# translation = (0,0,107) + Rz(-pi/4) * (0.07773732, -0.04214023, 133.52829791);
# quat_wxyz = (cos(-pi/8), 0, 0, sin(-pi/8)). The theta of every joint is the
# reading (theta_offset 0), as in the URDF. Limits from the URDF's <limit>.
# tests/test_kinematics_panda.cpp checks this table against a chain of the URDF's
# origins evaluated directly, to 1e-9 mm.
robot:
  name: Franka Panda (MDH, ball_link)
  convention: mdh
  joints:
    - {d: 333.0, a: 0.0,   alpha: 0.0,                 theta_offset: 0.0, min: -2.8973, max: 2.8973}
    - {d: 0.0,   a: 0.0,   alpha: -1.5707963267948966, theta_offset: 0.0, min: -1.7628, max: 1.7628}
    - {d: 316.0, a: 0.0,   alpha: 1.5707963267948966,  theta_offset: 0.0, min: -2.8973, max: 2.8973}
    - {d: 0.0,   a: 82.5,  alpha: 1.5707963267948966,  theta_offset: 0.0, min: -3.0718, max: -0.0698}
    - {d: 384.0, a: -82.5, alpha: -1.5707963267948966, theta_offset: 0.0, min: -2.8973, max: 2.8973}
    - {d: 0.0,   a: 0.0,   alpha: 1.5707963267948966,  theta_offset: 0.0, min: -0.0175, max: 3.7525}
    - {d: 0.0,   a: 88.0,  alpha: 1.5707963267948966,  theta_offset: 0.0, min: -2.8973, max: 2.8973}
  T_base_link0: {translation: [0.0, 0.0, 0.0], quat_wxyz: [1.0, 0.0, 0.0, 0.0]}
  T_linkN_flange: {translation: [0.02517094738610883, -0.08476622532720181, 240.52829790847534],
                   quat_wxyz: [0.9238795325112867, 0.0, 0.0, -0.3826834323650898]}
