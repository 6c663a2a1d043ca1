# Protocol scene kitchen-04 (format photohoi-scene/v1; see scenes/README.md). Made by scenes/author_scenes.py.
format: photohoi-scene/v1
scene_id: kitchen-04
description: drinks and a tray
support:
  id: table
  center_xy: [0.0, 0.0]
  size: [1.2, 0.8]
  top_height: 0.75
  thickness: 0.04
camera:
  eye: [-0.017, -0.819, 1.364]
  target: [0.0, 0.02, 0.75]
  fov_y_deg: 55.0
  width: 640
  height: 480
objects:
- id: bottle-1
  object: bottle
  position: [0.3715, 0.0271, 0.75]
  yaw_deg: -121.8
  color: green
- id: cup-1
  object: cup
  position: [-0.3334, -0.0734, 0.75]
  yaw_deg: 24.0
  color: blue
- id: tray-1
  object: tray
  position: [0.1, 0.0604, 0.75]
  yaw_deg: 9.1
  color: brown
- id: can-1
  object: can
  position: [-0.3295, 0.1355, 0.75]
  yaw_deg: 164.1
  color: red
instructions:
- id: i1
  text: I'm thirsty, put the bottle on the tray
  task: {action: place, interaction: bottle-1, relation: 'on', goal: tray-1}
- id: i2
  text: Put the can next to the cup
  task: {action: place, interaction: can-1, relation: next_to, goal: cup-1}
- id: i3
  text: Lift the bottle
  task: {action: pick_up, interaction: bottle-1, relation: lifted}
