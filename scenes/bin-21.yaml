# Protocol scene bin-21 (format photohoi-scene/v1; see scenes/README.md). Made by scenes/author_scenes.py.
format: photohoi-scene/v1
scene_id: bin-21
description: a bin, a block, a jar and a cup
support:
  id: table
  center_xy: [0.0, 0.0]
  size: [1.2, 0.8]
  top_height: 0.75
  thickness: 0.04
camera:
  eye: [-0.123, -0.927, 1.414]
  target: [0.0, 0.02, 0.75]
  fov_y_deg: 55.0
  width: 640
  height: 480
objects:
- id: bin-1
  object: bin
  position: [-0.0214, -0.0674, 0.75]
  yaw_deg: 47.4
  color: white
- id: block-1
  object: block
  position: [0.2878, 0.0718, 0.75]
  yaw_deg: 139.4
  color: yellow
- id: jar-1
  object: jar
  position: [0.1263, -0.1868, 0.75]
  yaw_deg: -111.5
  color: red
- id: cup-1
  object: cup
  position: [-0.371, 0.0593, 0.75]
  yaw_deg: 175.7
  color: green
instructions:
- id: i1
  text: Push the bin behind the jar
  task: {action: push, interaction: bin-1, relation: behind, goal: jar-1}
- id: i2
  text: Put the block in the bin
  task: {action: place, interaction: block-1, relation: in, goal: bin-1}
- id: i3
  text: Put the cup to the left of the jar
  task: {action: place, interaction: cup-1, relation: left_of, goal: jar-1}
