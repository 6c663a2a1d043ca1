# Protocol scene desk-27 (format photohoi-scene/v1; see scenes/README.md). Made by scenes/author_scenes.py.
format: photohoi-scene/v1
scene_id: desk-27
description: a marker, a remote, a cup and a bin
support:
  id: table
  center_xy: [0.0, 0.0]
  size: [1.2, 0.8]
  top_height: 0.75
  thickness: 0.04
camera:
  eye: [-0.123, -0.835, 1.432]
  target: [0.0, 0.02, 0.75]
  fov_y_deg: 55.0
  width: 640
  height: 480
objects:
- id: marker-1
  object: marker
  position: [-0.2091, 0.132, 0.75]
  yaw_deg: -33.7
  color: blue
- id: remote-1
  object: remote
  position: [0.0564, 0.1951, 0.75]
  yaw_deg: -158.7
  color: black
- id: cup-1
  object: cup
  position: [-0.0165, -0.1349, 0.75]
  yaw_deg: 100.4
  color: white
- id: bin-1
  object: bin
  position: [-0.2902, -0.135, 0.75]
  yaw_deg: 162.6
  color: grey
instructions:
- id: i1
  text: Put the marker in the cup
  task: {action: place, interaction: marker-1, relation: in, goal: cup-1}
- id: i2
  text: Put the remote in the bin
  task: {action: place, interaction: remote-1, relation: in, goal: bin-1}
- id: i3
  text: Pick up the marker
  task: {action: pick_up, interaction: marker-1, relation: lifted}
