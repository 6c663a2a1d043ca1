# Protocol scene bin-20 (format photohoi-scene/v1; see scenes/README.md). Made by scenes/author_scenes.py.
format: photohoi-scene/v1
scene_id: bin-20
description: a bin, a cereal box, a sponge and a remote
support:
  id: table
  center_xy: [0.0, 0.0]
  size: [1.2, 0.8]
  top_height: 0.75
  thickness: 0.04
camera:
  eye: [-0.036, -0.853, 1.376]
  target: [0.0, 0.02, 0.75]
  fov_y_deg: 55.0
  width: 640
  height: 480
objects:
- id: bin-1
  object: bin
  position: [-0.1605, -0.0451, 0.75]
  yaw_deg: 13.1
  color: grey
- id: cereal_box-1
  object: cereal_box
  position: [0.3115, 0.1076, 0.75]
  yaw_deg: -8.6
  color: yellow
- id: sponge-1
  object: sponge
  position: [0.3468, 0.2368, 0.75]
  yaw_deg: 94.1
  color: pink
- id: remote-1
  object: remote
  position: [-0.3655, 0.143, 0.75]
  yaw_deg: -167.5
  color: black
instructions:
- id: i1
  text: Push the bin to the right of the cereal box
  task: {action: push, interaction: bin-1, relation: right_of, goal: cereal_box-1}
- id: i2
  text: Put the sponge in the bin
  task: {action: place, interaction: sponge-1, relation: in, goal: bin-1}
- id: i3
  text: Put the remote in front of the bin
  task: {action: place, interaction: remote-1, relation: in_front_of, goal: bin-1}
