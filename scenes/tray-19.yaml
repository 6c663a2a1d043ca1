# Protocol scene tray-19 (format photohoi-scene/v1; see scenes/README.md). Made by scenes/author_scenes.py.
format: photohoi-scene/v1
scene_id: tray-19
description: a tray, a bin, a plate and a marker
support:
  id: table
  center_xy: [0.0, 0.0]
  size: [1.2, 0.8]
  top_height: 0.75
  thickness: 0.04
camera:
  eye: [0.051, -0.892, 1.419]
  target: [0.0, 0.02, 0.75]
  fov_y_deg: 55.0
  width: 640
  height: 480
objects:
- id: tray-1
  object: tray
  position: [-0.2889, 0.0489, 0.75]
  yaw_deg: -174.0
  color: brown
- id: bin-1
  object: bin
  position: [0.0827, -0.1381, 0.75]
  yaw_deg: -129.6
  color: blue
- id: plate-1
  object: plate
  position: [0.1506, 0.2028, 0.75]
  yaw_deg: 94.4
  color: white
- id: marker-1
  object: marker
  position: [0.3517, 0.1522, 0.75]
  yaw_deg: -100.3
  color: red
instructions:
- id: i1
  text: Push the tray to the left of the bin
  task: {action: push, interaction: tray-1, relation: left_of, goal: bin-1}
- id: i2
  text: Put the marker on the plate
  task: {action: place, interaction: marker-1, relation: 'on', goal: plate-1}
- id: i3
  text: Put the marker in the bin
  task: {action: place, interaction: marker-1, relation: in, goal: bin-1}
