# Protocol scene fruit-13 (format photohoi-scene/v1; see scenes/README.md). Made by scenes/author_scenes.py.
format: photohoi-scene/v1
scene_id: fruit-13
description: an orange, a tray, a mug and a knife
support:
  id: table
  center_xy: [0.0, 0.0]
  size: [1.2, 0.8]
  top_height: 0.75
  thickness: 0.04
camera:
  eye: [0.061, -0.877, 1.392]
  target: [0.0, 0.02, 0.75]
  fov_y_deg: 55.0
  width: 640
  height: 480
objects:
- id: orange-1
  object: orange
  position: [0.2505, 0.0445, 0.75]
  yaw_deg: -128.2
  color: orange
- id: tray-1
  object: tray
  position: [-0.0224, -0.0642, 0.75]
  yaw_deg: -137.1
  color: black
- id: mug-1
  object: mug
  position: [0.2163, 0.1892, 0.75]
  yaw_deg: 106.6
  color: green
- id: knife-1
  object: knife
  position: [0.3558, 0.0688, 0.75]
  yaw_deg: -77.0
  color: silver
instructions:
- id: i1
  text: Put the orange on the tray
  task: {action: place, interaction: orange-1, relation: 'on', goal: tray-1}
- id: i2
  text: Put the knife next to the mug
  task: {action: place, interaction: knife-1, relation: next_to, goal: mug-1}
- id: i3
  text: Pick up the orange
  task: {action: pick_up, interaction: orange-1, relation: lifted}
