# expect: error: records[1] (id 7).joints: expected 2 values, got 3
format: pointcal-dataset
version: 1
robot:
  name: two joints
  convention: dh
  joints:
    - {d: 290.0, a: 0.0, alpha: -1.5707963267948966, theta_offset: 0.0, min: -2.8, max: 2.8}
    - {d: 0.0, a: 270.0, alpha: 0.0, theta_offset: -1.5707963267948966, min: -1.9, max: 1.9}
laser: {origin: [0.0, 40.0, 30.0], direction: [0.0, 0.0, 1.0]}
fixture:
  name: edge case
  psds:
    - {id: PSD1, T_fixture_psd: {translation: [0, 0, 0], quat_wxyz: [1, 0, 0, 0]}, active_size: [10.0, 10.0], reflectance: 0.3}
    - {id: PSD2, T_fixture_psd: {translation: [60, 0, 0], quat_wxyz: [1, 0, 0, 0]}, active_size: [10.0, 10.0], reflectance: 0.3}
  targets:
    - {id: A, chain: [PSD1, PSD2]}
    - {id: P, chain: [PSD1]}
noise: {joint_rad: 1.0e-5, psd_mm: 0.002}
records:
  - {id: 0, target: P, joints: [0.1, 0.2], psd: {PSD1: {x: 0.001, y: -0.002, intensity: 0.8}}}
  - {id: 7, target: P, joints: [0.1, 0.2, 0.3], psd: {PSD1: {x: 0.001, y: -0.002, intensity: 0.8}}}
