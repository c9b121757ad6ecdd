# Unimation PUMA 560 in modified DH (Craig's convention), with the link
# parameters of B. Armstrong, O. Khatib, J. Burdick, "The explicit dynamic
# model and inertial parameters of the PUMA 560 arm", ICRA 1986 (as tabulated
# in P. Corke's Robotics Toolbox, mdl_puma560akb). Each entry holds
# alpha_{i-1}, a_{i-1}, d_i of Craig's table: T = Rx(alpha) Tx(a) Rz(theta) Tz(d).
# Joint limits from Unimation's PUMA 560 manual: ±160°, -225°..45°, -45°..225°,
# -110°..170°, -100°..100°, ±266°.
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
