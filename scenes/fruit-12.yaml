# Protocol scene fruit-12 (format photohoi-scene/v1; see scenes/README.md). Made by scenes/author_scenes.py.
format: photohoi-scene/v1
scene_id: fruit-12
description: a fruit bowl and a plate
support:
  id: table
  center_xy: [0.0, 0.0]
  size: [1.2, 0.8]
  top_height: 0.75
  thickness: 0.04
camera:
  eye: [0.003, -0.828, 1.365]
  target: [0.0, 0.02, 0.75]
  fov_y_deg: 55.0
  width: 640
  height: 480
objects:
- id: orange-1
  object: orange
  position: [0.3538, -0.127, 0.75]
  yaw_deg: -66.2
  color: orange
- id: banana-1
  object: banana
  position: [0.3257, 0.0969, 0.75]
  yaw_deg: -65.3
  color: yellow
- id: apple-1
  object: apple
  position: [-0.1881, 0.1429, 0.75]
  yaw_deg: -93.6
  color: red
- id: bowl-1
  object: bowl
  position: [0.0314, 0.102, 0.75]
  yaw_deg: 134.0
  color: white
- id: plate-1
  object: plate
  position: [-0.2716, -0.0852, 0.75]
  yaw_deg: 153.2
  color: white
instructions:
- id: i1
  text: Put the orange in the bowl
  task: {action: place, interaction: orange-1, relation: in, goal: bowl-1}
- id: i2
  text: Put the banana on the plate
  task: {action: place, interaction: banana-1, relation: 'on', goal: plate-1}
- id: i3
  text: Put the apple to the right of the bowl
  task: {action: place, interaction: apple-1, relation: right_of, goal: bowl-1}
