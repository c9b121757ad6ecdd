# A real cell with any controller bridged by the generic TCP robot protocol
# (docs/protocols/robot-tcp.md): a UR, KUKA or FANUC arm whose side runs a
# small script answering HELLO/LIMITS/STATE/JOINTS/MOVE/LASER. The PSD box
# streams over TCP; the camera comes through a GStreamer pipeline.
format: pointcal-cell
version: 1
robot: ../robots/ur5.yaml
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
session:
  view_joints: [[0.0, -1.2, 1.4, -1.8, -1.57, 0.0]]
  poses_per_target: {A: 12, B: 12, P: 8}
drivers:
  robot:
    driver: tcp
    address: 192.168.1.10:7000
    timeout_s: 2.0              # per request
    move_timeout_s: 60.0        # per MOVE
    max_move_rad: 1.5
  psd_box:
    transport: tcp
    address: 192.168.1.20:7100
  camera:
    driver: gstreamer
    pipeline: "v4l2src device=/dev/video2 ! video/x-raw,width=1280,height=1024 ! videoconvert ! video/x-raw,format=GRAY8 ! appsink drop=true max-buffers=1"
  laser:
    driver: robot-tcp           # the bridge script switches a digital output: LASER ON / LASER OFF
