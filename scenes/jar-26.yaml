# Protocol scene jar-26 (format photohoi-scene/v1; see scenes/README.md). Made by scenes/author_scenes.py.
format: photohoi-scene/v1
scene_id: jar-26
description: a spoon, a jar, a mug and a cup
support:
  id: table
  center_xy: [0.0, 0.0]
  size: [1.2, 0.8]
  top_height: 0.75
  thickness: 0.04
camera:
  eye: [0.057, -0.9, 1.432]
  target: [0.0, 0.02, 0.75]
  fov_y_deg: 55.0
  width: 640
  height: 480
objects:
- id: spoon-1
  object: spoon
  position: [0.0339, -0.207, 0.75]
  yaw_deg: 128.8
  color: silver
- id: jar-1
  object: jar
  position: [-0.2025, -0.1926, 0.75]
  yaw_deg: -28.9
  color: orange
- id: mug-1
  object: mug
  position: [-0.1355, 0.1147, 0.75]
  yaw_deg: 123.4
  color: white
- id: cup-1
  object: cup
  position: [0.1937, -0.0005, 0.75]
  yaw_deg: -103.2
  color: blue
instructions:
- id: i1
  text: Put the spoon next to the jar
  task: {action: place, interaction: spoon-1, relation: next_to, goal: jar-1}
- id: i2
  text: Put the jar to the right of the mug
  task: {action: place, interaction: jar-1, relation: right_of, goal: mug-1}
- id: i3
  text: Lift the cup
  task: {action: pick_up, interaction: cup-1, relation: lifted}
