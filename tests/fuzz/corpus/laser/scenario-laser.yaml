laser:
  origin: [0.0, 40.0, 30.0]
  direction: [0.0, 0.0, 1.0]
  tolerance: {position_mm: 1.0, angle_rad: 0.0175}
