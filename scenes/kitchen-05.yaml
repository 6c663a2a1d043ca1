# Protocol scene kitchen-05 (format photohoi-scene/v1; see scenes/README.md). Made by scenes/author_scenes.py.
format: photohoi-scene/v1
scene_id: kitchen-05
description: a can, a bowl, a spatula and a plate
support:
  id: table
  center_xy: [0.0, 0.0]
  size: [1.2, 0.8]
  top_height: 0.75
  thickness: 0.04
camera:
  eye: [0.124, -0.919, 1.304]
  target: [0.0, 0.02, 0.75]
  fov_y_deg: 55.0
  width: 640
  height: 480
objects:
- id: can-1
  object: can
  position: [-0.313, -0.0975, 0.75]
  yaw_deg: -65.2
  color: silver
- id: bowl-1
  object: bowl
  position: [0.2677, -0.0854, 0.75]
  yaw_deg: -41.5
  color: white
- id: spatula-1
  object: spatula
  position: [0.1314, -0.1704, 0.75]
  yaw_deg: 128.5
  color: black
- id: plate-1
  object: plate
  position: [0.1994, 0.1748, 0.75]
  yaw_deg: -52.5
  color: white
instructions:
- id: i1
  text: Put the can in front of the bowl
  task: {action: place, interaction: can-1, relation: in_front_of, goal: bowl-1}
- id: i2
  text: Put the spatula on the plate
  task: {action: place, interaction: spatula-1, relation: 'on', goal: plate-1}
- id: i3
  text: Pick up the can
  task: {action: pick_up, interaction: can-1, relation: lifted}
