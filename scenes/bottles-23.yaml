# Protocol scene bottles-23 (format photohoi-scene/v1; see scenes/README.md). Made by scenes/author_scenes.py.
format: photohoi-scene/v1
scene_id: bottles-23
description: two bottles, a cup and a tray
support:
  id: table
  center_xy: [0.0, 0.0]
  size: [1.2, 0.8]
  top_height: 0.75
  thickness: 0.04
camera:
  eye: [-0.059, -0.83, 1.408]
  target: [0.0, 0.02, 0.75]
  fov_y_deg: 55.0
  width: 640
  height: 480
objects:
- id: bottle-1
  object: bottle
  position: [-0.1893, 0.2396, 0.75]
  yaw_deg: -39.9
  color: green
- id: bottle-2
  object: bottle
  position: [-0.0525, 0.2164, 0.75]
  yaw_deg: -146.3
  color: blue
  scale: 1.1
- id: cup-1
  object: cup
  position: [-0.2346, -0.0497, 0.75]
  yaw_deg: -114.0
  color: white
- id: tray-1
  object: tray
  position: [0.0767, -0.0227, 0.75]
  yaw_deg: -72.0
  color: brown
instructions:
- id: i1
  text: Put the green bottle next to the cup
  task: {action: place, interaction: bottle-1, relation: next_to, goal: cup-1}
- id: i2
  text: Put the blue bottle on the tray
  task: {action: place, interaction: bottle-2, relation: 'on', goal: tray-1}
- id: i3
  text: Pick up the cup
  task: {action: pick_up, interaction: cup-1, relation: lifted}
