# Protocol scene cutlery-15 (format photohoi-scene/v1; see scenes/README.md). Made by scenes/author_scenes.py.
format: photohoi-scene/v1
scene_id: cutlery-15
description: kitchen tools, a bin, a tray and a can
support:
  id: table
  center_xy: [0.0, 0.0]
  size: [1.2, 0.8]
  top_height: 0.75
  thickness: 0.04
camera:
  eye: [-0.082, -0.907, 1.441]
  target: [0.0, 0.02, 0.75]
  fov_y_deg: 55.0
  width: 640
  height: 480
objects:
- id: spatula-1
  object: spatula
  position: [-0.3689, -0.004, 0.75]
  yaw_deg: -96.5
  color: black
- id: spoon-1
  object: spoon
  position: [-0.1496, -0.2194, 0.75]
  yaw_deg: -67.0
  color: silver
- id: bin-1
  object: bin
  position: [0.2172, -0.132, 0.75]
  yaw_deg: -138.8
  color: white
- id: tray-1
  object: tray
  position: [-0.0383, 0.1153, 0.75]
  yaw_deg: 5.6
  color: brown
- id: can-1
  object: can
  position: [-0.3111, 0.2054, 0.75]
  yaw_deg: -11.6
  color: green
instructions:
- id: i1
  text: Put the spatula in the bin
  task: {action: place, interaction: spatula-1, relation: in, goal: bin-1}
- id: i2
  text: Put the spoon on the tray
  task: {action: place, interaction: spoon-1, relation: 'on', goal: tray-1}
- id: i3
  text: Lift the spatula
  task: {action: pick_up, interaction: spatula-1, relation: lifted}
