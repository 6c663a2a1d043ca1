# Protocol scene living-30 (format photohoi-scene/v1; see scenes/README.md). Made by scenes/author_scenes.py.
format: photohoi-scene/v1
scene_id: living-30
description: a remote, fruit, a tray, a jar and a bottle
support:
  id: table
  center_xy: [0.0, 0.0]
  size: [1.2, 0.8]
  top_height: 0.75
  thickness: 0.04
camera:
  eye: [0.133, -0.914, 1.329]
  target: [0.0, 0.02, 0.75]
  fov_y_deg: 55.0
  width: 640
  height: 480
objects:
- id: remote-1
  object: remote
  position: [0.3403, 0.1527, 0.75]
  yaw_deg: -42.7
  color: black
- id: banana-1
  object: banana
  position: [0.329, -0.2168, 0.75]
  yaw_deg: 14.2
  color: yellow
- id: orange-1
  object: orange
  position: [-0.3309, 0.0184, 0.75]
  yaw_deg: -52.3
  color: orange
- id: tray-1
  object: tray
  position: [-0.0473, -0.0388, 0.75]
  yaw_deg: 160.8
  color: black
- id: jar-1
  object: jar
  position: [-0.271, 0.2286, 0.75]
  yaw_deg: -51.9
  color: red
- id: bottle-1
  object: bottle
  position: [0.3137, 0.0433, 0.75]
  yaw_deg: 10.6
  color: green
instructions:
- id: i1
  text: Put the remote next to the bottle
  task: {action: place, interaction: remote-1, relation: next_to, goal: bottle-1}
- id: i2
  text: Put the banana on the tray
  task: {action: place, interaction: banana-1, relation: 'on', goal: tray-1}
- id: i3
  text: Put the jar behind the orange
  task: {action: place, interaction: jar-1, relation: behind, goal: orange-1}
