# Instructions the offline parser must reject with ParseError: an unknown object, an ambiguous
# reference (a duplicate named without a colour/size/position), a colour no candidate has, no
# action verb, or a place command without a goal. Hand-written; see paraphrases.yaml.
- {scene: bottles-23, text: "Put the bottle on the tray"}
- {scene: bottles-23, text: "Put the cup next to the bottle"}
- {scene: mugs-24, text: "Pick up the mug"}
- {scene: mugs-24, text: "Put the spoon in the green mug"}
- {scene: cans-25, text: "Put the can in the bowl"}
- {scene: cans-25, text: "Push the sponge next to the can"}
- {scene: blocks-29, text: "Move the block onto the tray"}
- {scene: blocks-29, text: "Put the yellow block in the bowl"}
- {scene: kitchen-01, text: "Put the teapot on the plate"}
- {scene: kitchen-01, text: "Put the banana in the fridge"}
- {scene: desk-07, text: "Grab the stapler"}
- {scene: dish-16, text: "Place the fork on the tray"}
- {scene: fruit-12, text: "The apple is red"}
- {scene: sink-09, text: "What a lovely sponge"}
- {scene: kitchen-04, text: "Hello there!"}
- {scene: tray-19, text: "Put the marker"}
- {scene: pantry-11, text: "Put the red one next to the bin"}
