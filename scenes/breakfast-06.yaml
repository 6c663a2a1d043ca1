# Protocol scene breakfast-06 (format photohoi-scene/v1; see scenes/README.md). Made by scenes/author_scenes.py.
format: photohoi-scene/v1
scene_id: breakfast-06
description: 'breakfast: cereal, a bowl, a spoon, a mug and a banana'
support:
  id: table
  center_xy: [0.0, 0.0]
  size: [1.2, 0.8]
  top_height: 0.75
  thickness: 0.04
camera:
  eye: [0.142, -0.943, 1.352]
  target: [0.0, 0.02, 0.75]
  fov_y_deg: 55.0
  width: 640
  height: 480
objects:
- id: cereal_box-1
  object: cereal_box
  position: [-0.3117, -0.1474, 0.75]
  yaw_deg: -49.6
  color: yellow
- id: bowl-1
  object: bowl
  position: [0.366, 0.1214, 0.75]
  yaw_deg: 51.3
  color: white
- id: spoon-1
  object: spoon
  position: [-0.3481, 0.1954, 0.75]
  yaw_deg: -170.7
  color: silver
- id: mug-1
  object: mug
  position: [0.2869, -0.0451, 0.75]
  yaw_deg: -123.0
  color: blue
- id: banana-1
  object: banana
  position: [-0.2058, -0.0185, 0.75]
  yaw_deg: 163.4
  color: yellow
instructions:
- id: i1
  text: Push the cereal box behind the bowl
  task: {action: push, interaction: cereal_box-1, relation: behind, goal: bowl-1}
- id: i2
  text: Put the spoon in the bowl
  task: {action: place, interaction: spoon-1, relation: in, goal: bowl-1}
- id: i3
  text: Put the banana next to the cereal box
  task: {action: place, interaction: banana-1, relation: next_to, goal: cereal_box-1}
