# Protocol scene cans-25 (format photohoi-scene/v1; see scenes/README.md). Made by scenes/author_scenes.py.
format: photohoi-scene/v1
scene_id: cans-25
description: two cans, a bowl, a tray and a sponge
support:
  id: table
  center_xy: [0.0, 0.0]
  size: [1.2, 0.8]
  top_height: 0.75
  thickness: 0.04
camera:
  eye: [0.055, -0.877, 1.31]
  target: [0.0, 0.02, 0.75]
  fov_y_deg: 55.0
  width: 640
  height: 480
objects:
- id: can-1
  object: can
  position: [-0.2585, -0.1697, 0.75]
  yaw_deg: 35.7
  color: red
- id: can-2
  object: can
  position: [0.295, 0.2385, 0.75]
  yaw_deg: -164.8
  color: silver
- id: bowl-1
  object: bowl
  position: [0.1393, -0.1542, 0.75]
  yaw_deg: 22.9
  color: white
- id: tray-1
  object: tray
  position: [-0.0262, 0.1231, 0.75]
  yaw_deg: 24.3
  color: brown
- id: sponge-1
  object: sponge
  position: [-0.0691, -0.1889, 0.75]
  yaw_deg: -70.5
  color: yellow
instructions:
- id: i1
  text: Put the red can on the tray
  task: {action: place, interaction: can-1, relation: 'on', goal: tray-1}
- id: i2
  text: Put the silver can next to the bowl
  task: {action: place, interaction: can-2, relation: next_to, goal: bowl-1}
- id: i3
  text: Put the sponge in the bowl
  task: {action: place, interaction: sponge-1, relation: in, goal: bowl-1}
