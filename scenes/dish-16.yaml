# Protocol scene dish-16 (format photohoi-scene/v1; see scenes/README.md). Made by scenes/author_scenes.py.
format: photohoi-scene/v1
scene_id: dish-16
description: a plate, a tray, a cup and a sponge
support:
  id: table
  center_xy: [0.0, 0.0]
  size: [1.2, 0.8]
  top_height: 0.75
  thickness: 0.04
camera:
  eye: [-0.006, -0.863, 1.427]
  target: [0.0, 0.02, 0.75]
  fov_y_deg: 55.0
  width: 640
  height: 480
objects:
- id: plate-1
  object: plate
  position: [-0.2781, 0.145, 0.75]
  yaw_deg: -172.5
  color: white
- id: tray-1
  object: tray
  position: [0.1175, 0.1291, 0.75]
  yaw_deg: -140.2
  color: brown
- id: cup-1
  object: cup
  position: [0.0438, -0.1799, 0.75]
  yaw_deg: -161.8
  color: white
- id: sponge-1
  object: sponge
  position: [-0.181, -0.175, 0.75]
  yaw_deg: 6.2
  color: yellow
instructions:
- id: i1
  text: Put the plate on the tray
  task: {action: place, interaction: plate-1, relation: 'on', goal: tray-1}
- id: i2
  text: Put the sponge in front of the cup
  task: {action: place, interaction: sponge-1, relation: in_front_of, goal: cup-1}
- id: i3
  text: Put the cup on the plate
  task: {action: place, interaction: cup-1, relation: 'on', goal: plate-1}
