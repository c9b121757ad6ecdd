# The ABB IRB 120 in the URDF form of the robot section (CONTRACT.md §2b):
# the same arm as irb120.yaml (tests/test_datasets_urdf.cpp checks that their
# FK agree), read from irb120.urdf beside this file. tool0 is the flange.
robot:
  name: ABB IRB 120 (URDF)
  urdf: irb120.urdf
  base_link: base_link
  tip_link: tool0
