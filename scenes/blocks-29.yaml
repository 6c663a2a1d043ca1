# Protocol scene blocks-29 (format photohoi-scene/v1; see scenes/README.md). Made by scenes/author_scenes.py.
format: photohoi-scene/v1
scene_id: blocks-29
description: three toy blocks, a tray and a bowl
support:
  id: table
  center_xy: [0.0, 0.0]
  size: [1.2, 0.8]
  top_height: 0.75
  thickness: 0.04
camera:
  eye: [0.105, -0.932, 1.379]
  target: [0.0, 0.02, 0.75]
  fov_y_deg: 55.0
  width: 640
  height: 480
objects:
- id: block-1
  object: block
  position: [0.3111, -0.0744, 0.75]
  yaw_deg: 147.1
  color: red
- id: block-2
  object: block
  position: [0.2493, 0.0858, 0.75]
  yaw_deg: 6.2
  color: blue
- id: block-3
  object: block
  position: [0.1699, -0.1981, 0.75]
  yaw_deg: 24.6
  color: green
- id: tray-1
  object: tray
  position: [-0.0522, 0.1416, 0.75]
  yaw_deg: -11.2
  color: brown
- id: bowl-1
  object: bowl
  position: [-0.2279, -0.1615, 0.75]
  yaw_deg: -148.6
  color: white
instructions:
- id: i1
  text: Put the red block on the tray
  task: {action: place, interaction: block-1, relation: 'on', goal: tray-1}
- id: i2
  text: Put the blue block in the bowl
  task: {action: place, interaction: block-2, relation: in, goal: bowl-1}
- id: i3
  text: Push the green block to the left of the tray
  task: {action: push, interaction: block-3, relation: left_of, goal: tray-1}
