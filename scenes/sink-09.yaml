# Protocol scene sink-09 (format photohoi-scene/v1; see scenes/README.md). Made by scenes/author_scenes.py.
format: photohoi-scene/v1
scene_id: sink-09
description: 'by the sink: a sponge, a bowl, a plate and a bin'
support:
  id: table
  center_xy: [0.0, 0.0]
  size: [1.2, 0.8]
  top_height: 0.75
  thickness: 0.04
camera:
  eye: [0.051, -0.869, 1.435]
  target: [0.0, 0.02, 0.75]
  fov_y_deg: 55.0
  width: 640
  height: 480
objects:
- id: sponge-1
  object: sponge
  position: [-0.1119, -0.1828, 0.75]
  yaw_deg: 92.5
  color: green
- id: bowl-1
  object: bowl
  position: [-0.371, -0.136, 0.75]
  yaw_deg: 144.2
  color: white
- id: plate-1
  object: plate
  position: [-0.0606, 0.0495, 0.75]
  yaw_deg: 44.6
  color: white
- id: bin-1
  object: bin
  position: [0.1982, -0.0951, 0.75]
  yaw_deg: 69.2
  color: grey
instructions:
- id: i1
  text: Put the sponge in the bin
  task: {action: place, interaction: sponge-1, relation: in, goal: bin-1}
- id: i2
  text: Put the bowl on the plate
  task: {action: place, interaction: bowl-1, relation: 'on', goal: plate-1}
- id: i3
  text: Push the bin behind the plate
  task: {action: push, interaction: bin-1, relation: behind, goal: plate-1}
