# Protocol scene pantry-11 (format photohoi-scene/v1; see scenes/README.md). Made by scenes/author_scenes.py.
format: photohoi-scene/v1
scene_id: pantry-11
description: a jar, a bin, a bottle and an apple
support:
  id: table
  center_xy: [0.0, 0.0]
  size: [1.2, 0.8]
  top_height: 0.75
  thickness: 0.04
camera:
  eye: [-0.033, -0.925, 1.304]
  target: [0.0, 0.02, 0.75]
  fov_y_deg: 55.0
  width: 640
  height: 480
objects:
- id: jar-1
  object: jar
  position: [0.1741, 0.115, 0.75]
  yaw_deg: 63.8
  color: red
- id: bin-1
  object: bin
  position: [-0.167, 0.1154, 0.75]
  yaw_deg: 71.7
  color: blue
- id: bottle-1
  object: bottle
  position: [0.0544, 0.2333, 0.75]
  yaw_deg: -108.8
  color: white
- id: apple-1
  object: apple
  position: [-0.1295, -0.1408, 0.75]
  yaw_deg: -61.5
  color: red
instructions:
- id: i1
  text: Put the jar in the bin
  task: {action: place, interaction: jar-1, relation: in, goal: bin-1}
- id: i2
  text: Place the apple behind the bottle
  task: {action: place, interaction: apple-1, relation: behind, goal: bottle-1}
- id: i3
  text: Pick up the jar
  task: {action: pick_up, interaction: jar-1, relation: lifted}
