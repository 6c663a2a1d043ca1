# Protocol scene desk-08 (format photohoi-scene/v1; see scenes/README.md). Made by scenes/author_scenes.py.
format: photohoi-scene/v1
scene_id: desk-08
description: a remote, a tray, a sponge and a block
support:
  id: table
  center_xy: [0.0, 0.0]
  size: [1.2, 0.8]
  top_height: 0.75
  thickness: 0.04
camera:
  eye: [0.148, -0.843, 1.39]
  target: [0.0, 0.02, 0.75]
  fov_y_deg: 55.0
  width: 640
  height: 480
objects:
- id: remote-1
  object: remote
  position: [0.0922, -0.1376, 0.75]
  yaw_deg: 4.3
  color: grey
- id: tray-1
  object: tray
  position: [-0.2493, -0.1262, 0.75]
  yaw_deg: 161.7
  color: brown
- id: sponge-1
  object: sponge
  position: [0.3556, 0.1158, 0.75]
  yaw_deg: -126.2
  color: yellow
- id: block-1
  object: block
  position: [0.3086, -0.0675, 0.75]
  yaw_deg: -130.5
  color: green
instructions:
- id: i1
  text: Put the remote on the tray
  task: {action: place, interaction: remote-1, relation: 'on', goal: tray-1}
- id: i2
  text: Push the block to the right of the tray
  task: {action: push, interaction: block-1, relation: right_of, goal: tray-1}
- id: i3
  text: Put the sponge next to the remote
  task: {action: place, interaction: sponge-1, relation: next_to, goal: remote-1}
