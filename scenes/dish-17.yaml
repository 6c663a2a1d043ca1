# Protocol scene dish-17 (format photohoi-scene/v1; see scenes/README.md). Made by scenes/author_scenes.py.
format: photohoi-scene/v1
scene_id: dish-17
description: a plate, a bin, a bowl and a mug
support:
  id: table
  center_xy: [0.0, 0.0]
  size: [1.2, 0.8]
  top_height: 0.75
  thickness: 0.04
camera:
  eye: [-0.113, -0.833, 1.421]
  target: [0.0, 0.02, 0.75]
  fov_y_deg: 55.0
  width: 640
  height: 480
objects:
- id: plate-1
  object: plate
  position: [0.2875, -0.1333, 0.75]
  yaw_deg: -105.4
  color: blue
- id: bin-1
  object: bin
  position: [0.2851, 0.1834, 0.75]
  yaw_deg: -8.5
  color: grey
- id: bowl-1
  object: bowl
  position: [-0.1978, 0.0736, 0.75]
  yaw_deg: -141.4
  color: white
- id: mug-1
  object: mug
  position: [-0.0279, 0.1826, 0.75]
  yaw_deg: -72.9
  color: red
instructions:
- id: i1
  text: Put the plate next to the bin
  task: {action: place, interaction: plate-1, relation: next_to, goal: bin-1}
- id: i2
  text: Put the mug in the bin
  task: {action: place, interaction: mug-1, relation: in, goal: bin-1}
- id: i3
  text: Push the bowl to the left of the plate
  task: {action: push, interaction: bowl-1, relation: left_of, goal: plate-1}
