# Protocol scene cutlery-14 (format photohoi-scene/v1; see scenes/README.md). Made by scenes/author_scenes.py.
format: photohoi-scene/v1
scene_id: cutlery-14
description: cutlery with a plate, a bowl and a cup
support:
  id: table
  center_xy: [0.0, 0.0]
  size: [1.2, 0.8]
  top_height: 0.75
  thickness: 0.04
camera:
  eye: [0.054, -0.92, 1.409]
  target: [0.0, 0.02, 0.75]
  fov_y_deg: 55.0
  width: 640
  height: 480
objects:
- id: knife-1
  object: knife
  position: [-0.1411, -0.1043, 0.75]
  yaw_deg: 19.7
  color: silver
- id: spoon-1
  object: spoon
  position: [0.222, -0.1122, 0.75]
  yaw_deg: 134.4
  color: silver
- id: plate-1
  object: plate
  position: [-0.3212, 0.0232, 0.75]
  yaw_deg: -123.5
  color: white
- id: bowl-1
  object: bowl
  position: [0.0073, 0.062, 0.75]
  yaw_deg: 107.7
  color: blue
- id: cup-1
  object: cup
  position: [0.2924, 0.0254, 0.75]
  yaw_deg: 73.5
  color: red
instructions:
- id: i1
  text: Put the knife on the plate
  task: {action: place, interaction: knife-1, relation: 'on', goal: plate-1}
- id: i2
  text: Put the spoon in the cup
  task: {action: place, interaction: spoon-1, relation: in, goal: cup-1}
- id: i3
  text: Move the bowl behind the plate
  task: {action: place, interaction: bowl-1, relation: behind, goal: plate-1}
