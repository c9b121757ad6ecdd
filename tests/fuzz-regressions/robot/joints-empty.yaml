# expect: error: robot.joints: expected a non-empty list of joints
robot: {convention: dh, joints: []}
