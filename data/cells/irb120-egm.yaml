# A real cell (docs/protocols/cell.md): an ABB IRB 120 guided by EGM, the
# dual-PSD fixture read through the PSD box over UDP, the wrist camera on
# /dev/video0, the laser switched by the PSD box. Addresses are examples
# (ABB's service port network); change them to your cell's.
format: pointcal-cell
version: 1
robot: ../robots/irb120.yaml          # a file holding `robot:` (relative to this file), or the section inline
fixture: ../fixtures/dual-psd.yaml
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
  T_flange_camera: {translation: [0.0, -45.0, 25.0], quat_wxyz: [0.9800665778412416, -0.19866933079506122, 0.0, 0.0]}
noise: {joint_rad: 1.0e-5, psd_mm: 0.002}
session:
  view_joints: [[0.0331901, 0.0836024, 0.497384, 0.148173, 0.603374, -1.89326]]   # camera sees the tags (as in the default scenario)
  # The default scenario's protocol (docs/PROTOCOLS.md), for the same arm and fixture.
  poses_per_target: {A: 4, B: 4, P: 40}
  cone_range_rad: [0.15, 0.6]
  distance_range_mm: [100, 400]
drivers:
  robot:
    driver: egm                 # the controller's UDP device (UCdevice) sends to this computer's port
    listen: 0.0.0.0:6510
    max_speed_rad_s: 0.3        # reference ramp, per joint
    max_move_rad: 1.5           # refuse any single move longer than this on any joint
    tolerance_rad: 2.0e-4       # settled when every joint is this close ...
    settle_s: 0.2               # ... for this long
    timeout_s: 0.5              # no EGM message for this long: the link is lost
  psd_box:
    transport: udp
    address: 192.168.125.50:7100
    timeout_s: 1.0
    stale_after_s: 0.3
  camera:
    driver: v4l2
    device: 0                   # /dev/video0
    exposure: 150               # in the device's units (V4L2 exposure_absolute: 100 us)
  laser:
    driver: psd-box             # the box's laser output
