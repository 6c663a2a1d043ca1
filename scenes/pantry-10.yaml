# Protocol scene pantry-10 (format photohoi-scene/v1; see scenes/README.md). Made by scenes/author_scenes.py.
format: photohoi-scene/v1
scene_id: pantry-10
description: pantry items on a tray
support:
  id: table
  center_xy: [0.0, 0.0]
  size: [1.2, 0.8]
  top_height: 0.75
  thickness: 0.04
camera:
  eye: [0.08, -0.931, 1.37]
  target: [0.0, 0.02, 0.75]
  fov_y_deg: 55.0
  width: 640
  height: 480
objects:
- id: jar-1
  object: jar
  position: [0.0269, 0.225, 0.75]
  yaw_deg: -42.0
  color: orange
- id: can-1
  object: can
  position: [0.2683, -0.0824, 0.75]
  yaw_deg: -159.8
  color: red
- id: cereal_box-1
  object: cereal_box
  position: [0.2698, 0.1401, 0.75]
  yaw_deg: 151.3
  color: blue
- id: tray-1
  object: tray
  position: [-0.0058, -0.0918, 0.75]
  yaw_deg: 19.1
  color: brown
instructions:
- id: i1
  text: Put the jar on the tray
  task: {action: place, interaction: jar-1, relation: 'on', goal: tray-1}
- id: i2
  text: Put the can to the left of the jar
  task: {action: place, interaction: can-1, relation: left_of, goal: jar-1}
- id: i3
  text: Push the cereal box to the right of the tray
  task: {action: push, interaction: cereal_box-1, relation: right_of, goal: tray-1}
