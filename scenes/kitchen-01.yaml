# Protocol scene kitchen-01 (format photohoi-scene/v1; see scenes/README.md). Made by scenes/author_scenes.py.
format: photohoi-scene/v1
scene_id: kitchen-01
description: fruit and a mug on a kitchen table
support:
  id: table
  center_xy: [0.0, 0.0]
  size: [1.2, 0.8]
  top_height: 0.75
  thickness: 0.04
camera:
  eye: [0.094, -0.872, 1.393]
  target: [0.0, 0.02, 0.75]
  fov_y_deg: 55.0
  width: 640
  height: 480
objects:
- id: banana-1
  object: banana
  position: [0.2318, -0.1639, 0.75]
  yaw_deg: -122.4
  color: yellow
- id: plate-1
  object: plate
  position: [-0.119, 0.1303, 0.75]
  yaw_deg: -92.8
  color: white
- id: mug-1
  object: mug
  position: [0.3734, 0.1916, 0.75]
  yaw_deg: -161.8
  color: red
- id: apple-1
  object: apple
  position: [-0.2089, -0.1809, 0.75]
  yaw_deg: 3.3
  color: red
instructions:
- id: i1
  text: I am hungry, put the banana on the plate
  task: {action: place, interaction: banana-1, relation: 'on', goal: plate-1}
- id: i2
  text: Put the apple next to the mug
  task: {action: place, interaction: apple-1, relation: next_to, goal: mug-1}
- id: i3
  text: Pick up the mug
  task: {action: pick_up, interaction: mug-1, relation: lifted}
