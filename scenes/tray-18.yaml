# Protocol scene tray-18 (format photohoi-scene/v1; see scenes/README.md). Made by scenes/author_scenes.py.
format: photohoi-scene/v1
scene_id: tray-18
description: a tray, a cereal box, a block and a bottle
support:
  id: table
  center_xy: [0.0, 0.0]
  size: [1.2, 0.8]
  top_height: 0.75
  thickness: 0.04
camera:
  eye: [0.093, -0.818, 1.384]
  target: [0.0, 0.02, 0.75]
  fov_y_deg: 55.0
  width: 640
  height: 480
objects:
- id: tray-1
  object: tray
  position: [0.0966, -0.0211, 0.75]
  yaw_deg: 47.7
  color: black
- id: cereal_box-1
  object: cereal_box
  position: [-0.1509, 0.1784, 0.75]
  yaw_deg: -65.9
  color: red
- id: block-1
  object: block
  position: [-0.3557, 0.0178, 0.75]
  yaw_deg: 29.8
  color: blue
- id: bottle-1
  object: bottle
  position: [-0.0543, 0.2251, 0.75]
  yaw_deg: 97.8
  color: blue
instructions:
- id: i1
  text: Push the tray next to the cereal box
  task: {action: push, interaction: tray-1, relation: next_to, goal: cereal_box-1}
- id: i2
  text: Put the block on the tray
  task: {action: place, interaction: block-1, relation: 'on', goal: tray-1}
- id: i3
  text: Put the bottle behind the tray
  task: {action: place, interaction: bottle-1, relation: behind, goal: tray-1}
