# Protocol scene box-22 (format photohoi-scene/v1; see scenes/README.md). Made by scenes/author_scenes.py.
format: photohoi-scene/v1
scene_id: box-22
description: a cereal box, a bowl, a plate and an apple
support:
  id: table
  center_xy: [0.0, 0.0]
  size: [1.2, 0.8]
  top_height: 0.75
  thickness: 0.04
camera:
  eye: [0.029, -0.821, 1.326]
  target: [0.0, 0.02, 0.75]
  fov_y_deg: 55.0
  width: 640
  height: 480
objects:
- id: cereal_box-1
  object: cereal_box
  position: [-0.1965, 0.2361, 0.75]
  yaw_deg: -146.3
  color: blue
- id: bowl-1
  object: bowl
  position: [-0.2701, 0.0026, 0.75]
  yaw_deg: -96.9
  color: white
- id: plate-1
  object: plate
  position: [0.169, -0.0771, 0.75]
  yaw_deg: 88.8
  color: white
- id: apple-1
  object: apple
  position: [0.1205, 0.2356, 0.75]
  yaw_deg: -159.3
  color: green
instructions:
- id: i1
  text: Push the cereal box to the left of the plate
  task: {action: push, interaction: cereal_box-1, relation: left_of, goal: plate-1}
- id: i2
  text: I want a snack, put the apple on the plate
  task: {action: place, interaction: apple-1, relation: 'on', goal: plate-1}
- id: i3
  text: Put the bowl in front of the cereal box
  task: {action: place, interaction: bowl-1, relation: in_front_of, goal: cereal_box-1}
