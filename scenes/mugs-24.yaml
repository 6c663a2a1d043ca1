# Protocol scene mugs-24 (format photohoi-scene/v1; see scenes/README.md). Made by scenes/author_scenes.py.
format: photohoi-scene/v1
scene_id: mugs-24
description: two mugs, a plate, a spoon and a marker
support:
  id: table
  center_xy: [0.0, 0.0]
  size: [1.2, 0.8]
  top_height: 0.75
  thickness: 0.04
camera:
  eye: [-0.127, -0.827, 1.322]
  target: [0.0, 0.02, 0.75]
  fov_y_deg: 55.0
  width: 640
  height: 480
objects:
- id: mug-1
  object: mug
  position: [0.2809, -0.1748, 0.75]
  yaw_deg: -46.2
  color: red
- id: mug-2
  object: mug
  position: [0.1987, 0.0443, 0.75]
  yaw_deg: -8.2
  color: blue
  scale: 1.15
- id: plate-1
  object: plate
  position: [-0.1889, 0.1633, 0.75]
  yaw_deg: 42.3
  color: white
- id: spoon-1
  object: spoon
  position: [-0.1461, -0.1696, 0.75]
  yaw_deg: -3.1
  color: silver
- id: marker-1
  object: marker
  position: [0.143, 0.1861, 0.75]
  yaw_deg: 137.7
  color: black
instructions:
- id: i1
  text: Put the blue mug on the plate
  task: {action: place, interaction: mug-2, relation: 'on', goal: plate-1}
- id: i2
  text: Put the spoon in the red mug
  task: {action: place, interaction: spoon-1, relation: in, goal: mug-1}
- id: i3
  text: Put the marker behind the bigger mug
  task: {action: place, interaction: marker-1, relation: behind, goal: mug-2}
