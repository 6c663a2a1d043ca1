# Protocol scene sink-28 (format photohoi-scene/v1; see scenes/README.md). Made by scenes/author_scenes.py.
format: photohoi-scene/v1
scene_id: sink-28
description: a sponge, a plate, a spatula, a knife and a bowl
support:
  id: table
  center_xy: [0.0, 0.0]
  size: [1.2, 0.8]
  top_height: 0.75
  thickness: 0.04
camera:
  eye: [0.029, -0.895, 1.445]
  target: [0.0, 0.02, 0.75]
  fov_y_deg: 55.0
  width: 640
  height: 480
objects:
- id: sponge-1
  object: sponge
  position: [0.1733, 0.2086, 0.75]
  yaw_deg: 59.4
  color: green
- id: plate-1
  object: plate
  position: [-0.3496, -0.1426, 0.75]
  yaw_deg: -154.3
  color: white
- id: spatula-1
  object: spatula
  position: [0.3353, -0.1435, 0.75]
  yaw_deg: -49.5
  color: black
- id: knife-1
  object: knife
  position: [-0.1514, 0.0268, 0.75]
  yaw_deg: -32.8
  color: silver
- id: bowl-1
  object: bowl
  position: [-0.0867, 0.233, 0.75]
  yaw_deg: -31.6
  color: white
instructions:
- id: i1
  text: Put the sponge on the plate
  task: {action: place, interaction: sponge-1, relation: 'on', goal: plate-1}
- id: i2
  text: Put the spatula to the right of the bowl
  task: {action: place, interaction: spatula-1, relation: right_of, goal: bowl-1}
- id: i3
  text: Pick up the knife
  task: {action: pick_up, interaction: knife-1, relation: lifted}
