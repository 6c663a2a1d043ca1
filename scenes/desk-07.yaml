# Protocol scene desk-07 (format photohoi-scene/v1; see scenes/README.md). Made by scenes/author_scenes.py.
format: photohoi-scene/v1
scene_id: desk-07
description: a desk with a marker, a remote, a mug and a toy block
support:
  id: table
  center_xy: [0.0, 0.0]
  size: [1.2, 0.8]
  top_height: 0.75
  thickness: 0.04
camera:
  eye: [-0.13, -0.803, 1.394]
  target: [0.0, 0.02, 0.75]
  fov_y_deg: 55.0
  width: 640
  height: 480
objects:
- id: marker-1
  object: marker
  position: [-0.0872, 0.1789, 0.75]
  yaw_deg: 50.7
  color: black
- id: remote-1
  object: remote
  position: [0.0576, -0.1241, 0.75]
  yaw_deg: 55.6
  color: black
- id: mug-1
  object: mug
  position: [-0.1611, 0.2267, 0.75]
  yaw_deg: 28.8
  color: white
- id: block-1
  object: block
  position: [0.3507, 0.0417, 0.75]
  yaw_deg: 21.8
  color: red
instructions:
- id: i1
  text: Put the marker in the mug
  task: {action: place, interaction: marker-1, relation: in, goal: mug-1}
- id: i2
  text: Put the remote in front of the mug
  task: {action: place, interaction: remote-1, relation: in_front_of, goal: mug-1}
- id: i3
  text: Pick up the block
  task: {action: pick_up, interaction: block-1, relation: lifted}
