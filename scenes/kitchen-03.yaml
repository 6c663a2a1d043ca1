# Protocol scene kitchen-03 (format photohoi-scene/v1; see scenes/README.md). Made by scenes/author_scenes.py.
format: photohoi-scene/v1
scene_id: kitchen-03
description: a red mug, a white cup, a spoon and a plate
support:
  id: table
  center_xy: [0.0, 0.0]
  size: [1.2, 0.8]
  top_height: 0.75
  thickness: 0.04
camera:
  eye: [-0.144, -0.905, 1.404]
  target: [0.0, 0.02, 0.75]
  fov_y_deg: 55.0
  width: 640
  height: 480
objects:
- id: mug-1
  object: mug
  position: [0.1854, -0.0495, 0.75]
  yaw_deg: 155.2
  color: red
- id: cup-1
  object: cup
  position: [0.3661, 0.1647, 0.75]
  yaw_deg: -64.2
  color: white
- id: spoon-1
  object: spoon
  position: [-0.3291, 0.1035, 0.75]
  yaw_deg: 66.7
  color: silver
- id: plate-1
  object: plate
  position: [-0.0547, -0.1152, 0.75]
  yaw_deg: -161.6
  color: white
instructions:
- id: i1
  text: Put the spoon in the red mug
  task: {action: place, interaction: spoon-1, relation: in, goal: mug-1}
- id: i2
  text: Place the cup on the plate
  task: {action: place, interaction: cup-1, relation: 'on', goal: plate-1}
- id: i3
  text: Move the mug to the right of the plate
  task: {action: place, interaction: mug-1, relation: right_of, goal: plate-1}
