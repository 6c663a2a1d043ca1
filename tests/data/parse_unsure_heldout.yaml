# Held-out ambiguous instructions (issue 20, part 7), written with paraphrases_heldout.yaml and
# never used to tune the parser. Each has two or more readings that the scene cannot tell apart;
# the parser must not pick one silently: `parse` raises ParseError naming the readings, and
# `analyse` reports them as alternatives. `readings` lists the interaction objects that a person
# could mean (the instruction's goal is unambiguous in each).
- {scene: fruit-12, text: "put the fruit on the plate", readings: [banana-1, apple-1, orange-1]}
- {scene: kitchen-01, text: "the red one next to the plate", readings: [mug-1, apple-1]}
- {scene: mugs-24, text: "spoon in the cup", goal_readings: [mug-1, mug-2]}
- {scene: cans-25, text: "tin on the tray", readings: [can-1, can-2]}
- {scene: blocks-29, text: "cube in the bowl", readings: [block-1, block-2, block-3]}
- {scene: box-22, text: "the white thing in front of the box", readings: [bowl-1, plate-1]}
- {scene: kitchen-03, text: "spoon in the white one", goal_readings: [cup-1, plate-1]}
- {scene: cutlery-14, text: "the silver utensil on the plate", readings: [knife-1, spoon-1]}
- {scene: living-30, text: "Grab the fruit", readings: [banana-1, orange-1]}
- {scene: desk-07, text: "the black thing in the mug", readings: [marker-1, remote-1]}
- {scene: pantry-11, text: "the red one goes in the bin", readings: [jar-1, apple-1]}
- {scene: tray-18, text: "the blue one behind the tray", readings: [block-1, bottle-1]}
