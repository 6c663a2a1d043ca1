# Protocol scene kitchen-02 (format photohoi-scene/v1; see scenes/README.md). Made by scenes/author_scenes.py.
format: photohoi-scene/v1
scene_id: kitchen-02
description: an apple, an orange and a knife around a bowl
support:
  id: table
  center_xy: [0.0, 0.0]
  size: [1.2, 0.8]
  top_height: 0.75
  thickness: 0.04
camera:
  eye: [-0.05, -0.935, 1.382]
  target: [0.0, 0.02, 0.75]
  fov_y_deg: 55.0
  width: 640
  height: 480
objects:
- id: apple-1
  object: apple
  position: [-0.0707, -0.0154, 0.75]
  yaw_deg: 8.3
  color: green
- id: bowl-1
  object: bowl
  position: [-0.2303, -0.2141, 0.75]
  yaw_deg: 90.3
  color: blue
- id: orange-1
  object: orange
  position: [0.039, -0.0854, 0.75]
  yaw_deg: -11.4
  color: orange
- id: knife-1
  object: knife
  position: [-0.2635, 0.0525, 0.75]
  yaw_deg: 29.2
  color: silver
instructions:
- id: i1
  text: Put the apple in the bowl
  task: {action: place, interaction: apple-1, relation: in, goal: bowl-1}
- id: i2
  text: Move the orange to the left of the bowl
  task: {action: place, interaction: orange-1, relation: left_of, goal: bowl-1}
- id: i3
  text: Pick up the knife
  task: {action: pick_up, interaction: knife-1, relation: lifted}
