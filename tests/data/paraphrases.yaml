# Hand-written paraphrase set for the offline instruction parser (issue 4, "Parser accuracy").
#
# Each entry is one instruction as a person might say it to a robot looking at the scene, with
# the ground truth that the person means, in the scene's instance ids (see scenes/<scene>.yaml).
# The phrasings were written by hand, not generated from the parser's vocabulary: casual,
# polite and indirect requests, free-form reasons, attributes (colour, size, camera-frame
# position) where a scene has duplicates, synonyms, plurals and reordered clauses.
#
# Camera-frame facts used by the position/size entries (from the scene files):
#   bottles-23: bottle-1 green, image-left, smaller; bottle-2 blue, image-right, bigger (scale 1.1)
#   mugs-24:    mug-1 red, image-right, front, smaller; mug-2 blue, image-left, back, bigger
#   cans-25:    can-1 red, image-left, front; can-2 silver, image-right, back
#   blocks-29:  block-1 red, rightmost; block-2 blue, middle, backmost; block-3 green, leftmost, frontmost
#
# The instructions that must raise ParseError are in parse_errors.yaml.

# --- kitchen-01: banana-1, plate-1, mug-1 (red), apple-1 (red) -------------------------------
- {scene: kitchen-01, text: "I'm starving, could you put the banana onto the plate?", task: {action: place, interaction: banana-1, relation: "on", goal: plate-1}}
- {scene: kitchen-01, text: "Can you grab the mug for me", task: {action: pick_up, interaction: mug-1, relation: lifted, goal: null}}
- {scene: kitchen-01, text: "I'd like the apple over by the mug", task: {action: place, interaction: apple-1, relation: next_to, goal: mug-1}}
- {scene: kitchen-01, text: "Onto the plate, put the apple", task: {action: place, interaction: apple-1, relation: "on", goal: plate-1}}
- {scene: kitchen-01, text: "Nudge the plate behind the banana, please", task: {action: push, interaction: plate-1, relation: behind, goal: banana-1}}
- {scene: kitchen-01, text: "Please lift the coffee mug off the table", task: {action: pick_up, interaction: mug-1, relation: lifted, goal: null}}
- {scene: kitchen-01, text: "Would you mind placing the red mug to the left of the banana?", task: {action: place, interaction: mug-1, relation: left_of, goal: banana-1}}
# --- kitchen-02: apple-1 (green), bowl-1 (blue), orange-1, knife-1 ---------------------------
- {scene: kitchen-02, text: "Drop the green apple into the blue bowl", task: {action: place, interaction: apple-1, relation: in, goal: bowl-1}}
- {scene: kitchen-02, text: "hey, can you move that orange so it sits left of the bowl", task: {action: place, interaction: orange-1, relation: left_of, goal: bowl-1}}
- {scene: kitchen-02, text: "Pick the knife up, please.", task: {action: pick_up, interaction: knife-1, relation: lifted, goal: null}}
- {scene: kitchen-02, text: "Put the orange beside the apple", task: {action: place, interaction: orange-1, relation: next_to, goal: apple-1}}
- {scene: kitchen-02, text: "Could you stick the knife in front of the bowl?", task: {action: place, interaction: knife-1, relation: in_front_of, goal: bowl-1}}
- {scene: kitchen-02, text: "Shove the bowl over to the right of the orange", task: {action: push, interaction: bowl-1, relation: right_of, goal: orange-1}}
- {scene: kitchen-02, text: "I want the apple in the bowl", task: {action: place, interaction: apple-1, relation: in, goal: bowl-1}}
# --- kitchen-03: mug-1 (red), cup-1 (white), spoon-1, plate-1 (white) ------------------------
- {scene: kitchen-03, text: "Pop the spoon in the mug", task: {action: place, interaction: spoon-1, relation: in, goal: mug-1}}
- {scene: kitchen-03, text: "Can you set the white cup on top of the plate", task: {action: place, interaction: cup-1, relation: "on", goal: plate-1}}
- {scene: kitchen-03, text: "Put the mug on the right side of the plate", task: {action: place, interaction: mug-1, relation: right_of, goal: plate-1}}
- {scene: kitchen-03, text: "lift the spoon", task: {action: pick_up, interaction: spoon-1, relation: lifted, goal: null}}
- {scene: kitchen-03, text: "Could you place the spoon next to the plate?", task: {action: place, interaction: spoon-1, relation: next_to, goal: plate-1}}
- {scene: kitchen-03, text: "I want my tea mug behind the cup", task: {action: place, interaction: mug-1, relation: behind, goal: cup-1}}
- {scene: kitchen-03, text: "Push the plate in front of the mug", task: {action: push, interaction: plate-1, relation: in_front_of, goal: mug-1}}
# --- kitchen-04: bottle-1 (green), cup-1 (blue), tray-1, can-1 (red) -------------------------
- {scene: kitchen-04, text: "I'm thirsty, grab the water bottle", task: {action: pick_up, interaction: bottle-1, relation: lifted, goal: null}}
- {scene: kitchen-04, text: "Put the soda can beside the blue cup", task: {action: place, interaction: can-1, relation: next_to, goal: cup-1}}
- {scene: kitchen-04, text: "On the tray, please place the bottle", task: {action: place, interaction: bottle-1, relation: "on", goal: tray-1}}
- {scene: kitchen-04, text: "Could you put the cup in front of the tray?", task: {action: place, interaction: cup-1, relation: in_front_of, goal: tray-1}}
- {scene: kitchen-04, text: "slide the can to the left of the cup", task: {action: push, interaction: can-1, relation: left_of, goal: cup-1}}
- {scene: kitchen-04, text: "Take the can and set it down on the tray", task: {action: place, interaction: can-1, relation: "on", goal: tray-1}}
- {scene: kitchen-04, text: "Lift up the drink can", task: {action: pick_up, interaction: can-1, relation: lifted, goal: null}}
# --- kitchen-05: can-1 (silver), bowl-1, spatula-1, plate-1 ----------------------------------
- {scene: kitchen-05, text: "Please put the can in front of the bowl", task: {action: place, interaction: can-1, relation: in_front_of, goal: bowl-1}}
- {scene: kitchen-05, text: "Lay the spatula across the plate", task: {action: place, interaction: spatula-1, relation: "on", goal: plate-1}}
- {scene: kitchen-05, text: "pick up the silver can", task: {action: pick_up, interaction: can-1, relation: lifted, goal: null}}
- {scene: kitchen-05, text: "Put the flipper next to the can", task: {action: place, interaction: spatula-1, relation: next_to, goal: can-1}}
- {scene: kitchen-05, text: "Could you move the bowl behind the plate", task: {action: place, interaction: bowl-1, relation: behind, goal: plate-1}}
- {scene: kitchen-05, text: "Drag the plate to the left of the bowl", task: {action: push, interaction: plate-1, relation: left_of, goal: bowl-1}}
- {scene: kitchen-05, text: "I need the turner in the bowl", task: {action: place, interaction: spatula-1, relation: in, goal: bowl-1}}
# --- breakfast-06: cereal_box-1 (yellow), bowl-1, spoon-1, mug-1 (blue), banana-1 (yellow) ----
- {scene: breakfast-06, text: "Time for breakfast! Put the spoon in the cereal bowl", task: {action: place, interaction: spoon-1, relation: in, goal: bowl-1}}
- {scene: breakfast-06, text: "Push the box of cereal behind the bowl", task: {action: push, interaction: cereal_box-1, relation: behind, goal: bowl-1}}
- {scene: breakfast-06, text: "Set the banana down next to the cereal", task: {action: place, interaction: banana-1, relation: next_to, goal: cereal_box-1}}
- {scene: breakfast-06, text: "Could you lift the blue mug?", task: {action: pick_up, interaction: mug-1, relation: lifted, goal: null}}
- {scene: breakfast-06, text: "Put the mug to the right of the bowl", task: {action: place, interaction: mug-1, relation: right_of, goal: bowl-1}}
- {scene: breakfast-06, text: "I'd like the banana in the bowl, please", task: {action: place, interaction: banana-1, relation: in, goal: bowl-1}}
- {scene: breakfast-06, text: "Move the tea mug in front of the cereal box", task: {action: place, interaction: mug-1, relation: in_front_of, goal: cereal_box-1}}
# --- desk-07: marker-1 (black), remote-1 (black), mug-1 (white), block-1 (red) ----------------
- {scene: desk-07, text: "Stick the marker in the mug", task: {action: place, interaction: marker-1, relation: in, goal: mug-1}}
- {scene: desk-07, text: "Put the TV remote in front of the mug", task: {action: place, interaction: remote-1, relation: in_front_of, goal: mug-1}}
- {scene: desk-07, text: "Could you pick up the toy block?", task: {action: pick_up, interaction: block-1, relation: lifted, goal: null}}
- {scene: desk-07, text: "Put the felt pen next to the remote", task: {action: place, interaction: marker-1, relation: next_to, goal: remote-1}}
- {scene: desk-07, text: "Nudge the red block behind the remote", task: {action: push, interaction: block-1, relation: behind, goal: remote-1}}
- {scene: desk-07, text: "Place the clicker left of the block", task: {action: place, interaction: remote-1, relation: left_of, goal: block-1}}
- {scene: desk-07, text: "grab the white mug", task: {action: pick_up, interaction: mug-1, relation: lifted, goal: null}}
# --- desk-08: remote-1 (grey), tray-1, sponge-1 (yellow), block-1 (green) --------------------
- {scene: desk-08, text: "Please set the remote on the tray", task: {action: place, interaction: remote-1, relation: "on", goal: tray-1}}
- {scene: desk-08, text: "Push the green cube to the right of the tray", task: {action: push, interaction: block-1, relation: right_of, goal: tray-1}}
- {scene: desk-08, text: "Put the sponge by the remote", task: {action: place, interaction: sponge-1, relation: next_to, goal: remote-1}}
- {scene: desk-08, text: "Lift the sponge", task: {action: pick_up, interaction: sponge-1, relation: lifted, goal: null}}
- {scene: desk-08, text: "Could you slide the tray behind the block", task: {action: push, interaction: tray-1, relation: behind, goal: block-1}}
- {scene: desk-08, text: "The block should go on the tray", task: {action: place, interaction: block-1, relation: "on", goal: tray-1}}
- {scene: desk-08, text: "Move the grey remote in front of the sponge", task: {action: place, interaction: remote-1, relation: in_front_of, goal: sponge-1}}
# --- pantry-10: jar-1 (orange), can-1 (red), cereal_box-1 (blue), tray-1 ---------------------
- {scene: pantry-10, text: "Put the jam jar onto the tray", task: {action: place, interaction: jar-1, relation: "on", goal: tray-1}}
- {scene: pantry-10, text: "Set the can to the left of the jar", task: {action: place, interaction: can-1, relation: left_of, goal: jar-1}}
- {scene: pantry-10, text: "push the cereal to the right of the tray", task: {action: push, interaction: cereal_box-1, relation: right_of, goal: tray-1}}
- {scene: pantry-10, text: "Pick up the red can", task: {action: pick_up, interaction: can-1, relation: lifted, goal: null}}
- {scene: pantry-10, text: "Put the cereal box behind the tray", task: {action: place, interaction: cereal_box-1, relation: behind, goal: tray-1}}
- {scene: pantry-10, text: "Can you place the can next to the cereal box please", task: {action: place, interaction: can-1, relation: next_to, goal: cereal_box-1}}
- {scene: pantry-10, text: "Slide the tray in front of the jar", task: {action: push, interaction: tray-1, relation: in_front_of, goal: jar-1}}
# --- pantry-11: jar-1 (red), bin-1 (blue), bottle-1 (white), apple-1 (red) -------------------
- {scene: pantry-11, text: "Toss the jar in the bin", task: {action: place, interaction: jar-1, relation: in, goal: bin-1}}
- {scene: pantry-11, text: "Put the apple behind the bottle", task: {action: place, interaction: apple-1, relation: behind, goal: bottle-1}}
- {scene: pantry-11, text: "pick the jar up", task: {action: pick_up, interaction: jar-1, relation: lifted, goal: null}}
- {scene: pantry-11, text: "Could you put the bottle in the blue bin?", task: {action: place, interaction: bottle-1, relation: in, goal: bin-1}}
- {scene: pantry-11, text: "Put the apple in front of the jar", task: {action: place, interaction: apple-1, relation: in_front_of, goal: jar-1}}
- {scene: pantry-11, text: "Shove the bin next to the bottle", task: {action: push, interaction: bin-1, relation: next_to, goal: bottle-1}}
- {scene: pantry-11, text: "Move the water bottle to the left of the apple", task: {action: place, interaction: bottle-1, relation: left_of, goal: apple-1}}
# --- sink-09: sponge-1 (green), bowl-1, plate-1, bin-1 (grey) --------------------------------
- {scene: sink-09, text: "Throw the sponge in the bin", task: {action: place, interaction: sponge-1, relation: in, goal: bin-1}}
- {scene: sink-09, text: "Stack the bowl on the plate", task: {action: place, interaction: bowl-1, relation: "on", goal: plate-1}}
- {scene: sink-09, text: "Push the bin behind the dish", task: {action: push, interaction: bin-1, relation: behind, goal: plate-1}}
- {scene: sink-09, text: "Pick up the green sponge", task: {action: pick_up, interaction: sponge-1, relation: lifted, goal: null}}
- {scene: sink-09, text: "Put the sponge in the bowl, it's dirty", task: {action: place, interaction: sponge-1, relation: in, goal: bowl-1}}
- {scene: sink-09, text: "Please move the plate next to the bin", task: {action: place, interaction: plate-1, relation: next_to, goal: bin-1}}
- {scene: sink-09, text: "Could you put the bowl to the right of the bin?", task: {action: place, interaction: bowl-1, relation: right_of, goal: bin-1}}
# --- fruit-12: orange-1, banana-1, apple-1 (red), bowl-1, plate-1 ----------------------------
- {scene: fruit-12, text: "Put the orange in the fruit bowl", task: {action: place, interaction: orange-1, relation: in, goal: bowl-1}}
- {scene: fruit-12, text: "The banana goes on the plate", task: {action: place, interaction: banana-1, relation: "on", goal: plate-1}}
- {scene: fruit-12, text: "Put the red apple to the right of the bowl", task: {action: place, interaction: apple-1, relation: right_of, goal: bowl-1}}
- {scene: fruit-12, text: "Could you lift the banana?", task: {action: pick_up, interaction: banana-1, relation: lifted, goal: null}}
- {scene: fruit-12, text: "Place the apple on the dinner plate", task: {action: place, interaction: apple-1, relation: "on", goal: plate-1}}
- {scene: fruit-12, text: "I'd like the orange next to the bananas", task: {action: place, interaction: orange-1, relation: next_to, goal: banana-1}}
- {scene: fruit-12, text: "Slide the plate behind the bowl", task: {action: push, interaction: plate-1, relation: behind, goal: bowl-1}}
# --- fruit-13: orange-1, tray-1 (black), mug-1 (green), knife-1 ------------------------------
- {scene: fruit-13, text: "Set the navel orange on the tray", task: {action: place, interaction: orange-1, relation: "on", goal: tray-1}}
- {scene: fruit-13, text: "Put the knife beside the mug", task: {action: place, interaction: knife-1, relation: next_to, goal: mug-1}}
- {scene: fruit-13, text: "Please pick up the orange", task: {action: pick_up, interaction: orange-1, relation: lifted, goal: null}}
- {scene: fruit-13, text: "Put the orange in the green mug", task: {action: place, interaction: orange-1, relation: in, goal: mug-1}}
- {scene: fruit-13, text: "Place the kitchen knife on the black tray", task: {action: place, interaction: knife-1, relation: "on", goal: tray-1}}
- {scene: fruit-13, text: "Push the mug to the left of the orange", task: {action: push, interaction: mug-1, relation: left_of, goal: orange-1}}
- {scene: fruit-13, text: "Grab the knife", task: {action: pick_up, interaction: knife-1, relation: lifted, goal: null}}
# --- cutlery-14: knife-1, spoon-1 (both silver), plate-1, bowl-1 (blue), cup-1 (red) ----------
- {scene: cutlery-14, text: "Lay the knife on the plate", task: {action: place, interaction: knife-1, relation: "on", goal: plate-1}}
- {scene: cutlery-14, text: "Put the spoon in the red cup", task: {action: place, interaction: spoon-1, relation: in, goal: cup-1}}
- {scene: cutlery-14, text: "Move the soup bowl behind the plate", task: {action: place, interaction: bowl-1, relation: behind, goal: plate-1}}
- {scene: cutlery-14, text: "Could you put the cup next to the bowl?", task: {action: place, interaction: cup-1, relation: next_to, goal: bowl-1}}
- {scene: cutlery-14, text: "Pick up the table knife", task: {action: pick_up, interaction: knife-1, relation: lifted, goal: null}}
- {scene: cutlery-14, text: "Set the dessert spoon to the right of the knife", task: {action: place, interaction: spoon-1, relation: right_of, goal: knife-1}}
- {scene: cutlery-14, text: "Slide the plate in front of the cup", task: {action: push, interaction: plate-1, relation: in_front_of, goal: cup-1}}
# --- cutlery-15: spatula-1, spoon-1, bin-1 (white), tray-1, can-1 (green) --------------------
- {scene: cutlery-15, text: "Put the spatula into the bin", task: {action: place, interaction: spatula-1, relation: in, goal: bin-1}}
- {scene: cutlery-15, text: "Set the spoon on the tray", task: {action: place, interaction: spoon-1, relation: "on", goal: tray-1}}
- {scene: cutlery-15, text: "Lift the kitchen spatula", task: {action: pick_up, interaction: spatula-1, relation: lifted, goal: null}}
- {scene: cutlery-15, text: "Put the can next to the tray", task: {action: place, interaction: can-1, relation: next_to, goal: tray-1}}
- {scene: cutlery-15, text: "Drop the spoon in the storage bin", task: {action: place, interaction: spoon-1, relation: in, goal: bin-1}}
- {scene: cutlery-15, text: "Push the green can behind the tray", task: {action: push, interaction: can-1, relation: behind, goal: tray-1}}
- {scene: cutlery-15, text: "Can you put the bin to the left of the spoon", task: {action: place, interaction: bin-1, relation: left_of, goal: spoon-1}}
# --- dish-16: plate-1 (white), tray-1, cup-1 (white), sponge-1 (yellow) ----------------------
- {scene: dish-16, text: "Put the plate on the serving tray", task: {action: place, interaction: plate-1, relation: "on", goal: tray-1}}
- {scene: dish-16, text: "Place the sponge in front of the cup", task: {action: place, interaction: sponge-1, relation: in_front_of, goal: cup-1}}
- {scene: dish-16, text: "Set the cup down on the plate", task: {action: place, interaction: cup-1, relation: "on", goal: plate-1}}
- {scene: dish-16, text: "Pick up the yellow sponge", task: {action: pick_up, interaction: sponge-1, relation: lifted, goal: null}}
- {scene: dish-16, text: "Put the sponge in the cup", task: {action: place, interaction: sponge-1, relation: in, goal: cup-1}}
- {scene: dish-16, text: "Push the tray to the left of the plate", task: {action: push, interaction: tray-1, relation: left_of, goal: plate-1}}
- {scene: dish-16, text: "Move the cup behind the tray", task: {action: place, interaction: cup-1, relation: behind, goal: tray-1}}
# --- dish-17: plate-1 (blue), bin-1 (grey), bowl-1 (white), mug-1 (red) ----------------------
- {scene: dish-17, text: "Set the blue plate next to the bin", task: {action: place, interaction: plate-1, relation: next_to, goal: bin-1}}
- {scene: dish-17, text: "Put the mug in the bin, it's chipped", task: {action: place, interaction: mug-1, relation: in, goal: bin-1}}
- {scene: dish-17, text: "Slide the bowl left of the plate", task: {action: push, interaction: bowl-1, relation: left_of, goal: plate-1}}
- {scene: dish-17, text: "Lift the red mug", task: {action: pick_up, interaction: mug-1, relation: lifted, goal: null}}
- {scene: dish-17, text: "Put the bowl on the plate", task: {action: place, interaction: bowl-1, relation: "on", goal: plate-1}}
- {scene: dish-17, text: "Put the mug in front of the bowl", task: {action: place, interaction: mug-1, relation: in_front_of, goal: bowl-1}}
- {scene: dish-17, text: "I'd like the bin behind the mug", task: {action: place, interaction: bin-1, relation: behind, goal: mug-1}}
# --- tray-18: tray-1 (black), cereal_box-1 (red), block-1 (blue), bottle-1 (blue) -------------
- {scene: tray-18, text: "Shove the tray over next to the cereal", task: {action: push, interaction: tray-1, relation: next_to, goal: cereal_box-1}}
- {scene: tray-18, text: "Put the toy block on the tray", task: {action: place, interaction: block-1, relation: "on", goal: tray-1}}
- {scene: tray-18, text: "Place the water bottle behind the black tray", task: {action: place, interaction: bottle-1, relation: behind, goal: tray-1}}
- {scene: tray-18, text: "Pick up the cereal box", task: {action: pick_up, interaction: cereal_box-1, relation: lifted, goal: null}}
- {scene: tray-18, text: "Put the block next to the bottle", task: {action: place, interaction: block-1, relation: next_to, goal: bottle-1}}
- {scene: tray-18, text: "Move the bottle onto the tray", task: {action: place, interaction: bottle-1, relation: "on", goal: tray-1}}
- {scene: tray-18, text: "Slide the block in front of the cereal box", task: {action: push, interaction: block-1, relation: in_front_of, goal: cereal_box-1}}
# --- tray-19: tray-1 (brown), bin-1 (blue), plate-1, marker-1 (red) --------------------------
- {scene: tray-19, text: "Nudge the tray to the left of the blue bin", task: {action: push, interaction: tray-1, relation: left_of, goal: bin-1}}
- {scene: tray-19, text: "Could you lay the marker on the plate?", task: {action: place, interaction: marker-1, relation: "on", goal: plate-1}}
- {scene: tray-19, text: "Throw the marker in the bin", task: {action: place, interaction: marker-1, relation: in, goal: bin-1}}
- {scene: tray-19, text: "Put the plate on the tray", task: {action: place, interaction: plate-1, relation: "on", goal: tray-1}}
- {scene: tray-19, text: "Lift the plate", task: {action: pick_up, interaction: plate-1, relation: lifted, goal: null}}
- {scene: tray-19, text: "Move the marker next to the tray", task: {action: place, interaction: marker-1, relation: next_to, goal: tray-1}}
- {scene: tray-19, text: "Put the plate in the bin", task: {action: place, interaction: plate-1, relation: in, goal: bin-1}}
# --- bin-20: bin-1 (grey), cereal_box-1 (yellow), sponge-1 (pink), remote-1 (black) -----------
- {scene: bin-20, text: "Slide the basket to the right of the cereal", task: {action: push, interaction: bin-1, relation: right_of, goal: cereal_box-1}}
- {scene: bin-20, text: "Toss the pink sponge into the bin", task: {action: place, interaction: sponge-1, relation: in, goal: bin-1}}
- {scene: bin-20, text: "Leave the remote in front of the bin", task: {action: place, interaction: remote-1, relation: in_front_of, goal: bin-1}}
- {scene: bin-20, text: "Pick up the remote control", task: {action: pick_up, interaction: remote-1, relation: lifted, goal: null}}
- {scene: bin-20, text: "Put the remote in the bin", task: {action: place, interaction: remote-1, relation: in, goal: bin-1}}
- {scene: bin-20, text: "Move the sponge behind the cereal box", task: {action: place, interaction: sponge-1, relation: behind, goal: cereal_box-1}}
- {scene: bin-20, text: "Put the cereal box next to the bin", task: {action: place, interaction: cereal_box-1, relation: next_to, goal: bin-1}}
# --- bin-21: bin-1 (white), block-1 (yellow), jar-1 (red), cup-1 (green) ---------------------
- {scene: bin-21, text: "Could you push the bin back behind the jar?", task: {action: push, interaction: bin-1, relation: behind, goal: jar-1}}
- {scene: bin-21, text: "Drop the yellow block into the bin", task: {action: place, interaction: block-1, relation: in, goal: bin-1}}
- {scene: bin-21, text: "Set the green cup on the left side of the jar", task: {action: place, interaction: cup-1, relation: left_of, goal: jar-1}}
- {scene: bin-21, text: "Pick up the glass jar", task: {action: pick_up, interaction: jar-1, relation: lifted, goal: null}}
- {scene: bin-21, text: "Put the block in the cup", task: {action: place, interaction: block-1, relation: in, goal: cup-1}}
- {scene: bin-21, text: "Put the jar in the bin", task: {action: place, interaction: jar-1, relation: in, goal: bin-1}}
- {scene: bin-21, text: "Slide the cup next to the block", task: {action: push, interaction: cup-1, relation: next_to, goal: block-1}}
# --- box-22: cereal_box-1 (blue), bowl-1, plate-1 (both white), apple-1 (green) ---------------
- {scene: box-22, text: "Shove the cereal box to the plate's left", task: {action: push, interaction: cereal_box-1, relation: left_of, goal: plate-1}}
- {scene: box-22, text: "I could use a snack, set the apple on the plate", task: {action: place, interaction: apple-1, relation: "on", goal: plate-1}}
- {scene: box-22, text: "Put the cereal bowl in front of the box of cereal", task: {action: place, interaction: bowl-1, relation: in_front_of, goal: cereal_box-1}}
- {scene: box-22, text: "Put the apple in the bowl", task: {action: place, interaction: apple-1, relation: in, goal: bowl-1}}
- {scene: box-22, text: "Lift the green apple", task: {action: pick_up, interaction: apple-1, relation: lifted, goal: null}}
- {scene: box-22, text: "Put the plate next to the bowl", task: {action: place, interaction: plate-1, relation: next_to, goal: bowl-1}}
- {scene: box-22, text: "Move the bowl onto the plate", task: {action: place, interaction: bowl-1, relation: "on", goal: plate-1}}
# --- bottles-23: bottle-1 (green, left, smaller), bottle-2 (blue, right, bigger), cup-1, tray-1
- {scene: bottles-23, text: "Stand the green bottle beside the cup", task: {action: place, interaction: bottle-1, relation: next_to, goal: cup-1}}
- {scene: bottles-23, text: "Put the bigger bottle on the tray", task: {action: place, interaction: bottle-2, relation: "on", goal: tray-1}}
- {scene: bottles-23, text: "Could you pick the cup up for me?", task: {action: pick_up, interaction: cup-1, relation: lifted, goal: null}}
- {scene: bottles-23, text: "Move the left bottle onto the tray", task: {action: place, interaction: bottle-1, relation: "on", goal: tray-1}}
- {scene: bottles-23, text: "Slide the blue bottle in front of the cup", task: {action: push, interaction: bottle-2, relation: in_front_of, goal: cup-1}}
- {scene: bottles-23, text: "Put the smaller bottle behind the tray", task: {action: place, interaction: bottle-1, relation: behind, goal: tray-1}}
- {scene: bottles-23, text: "Lift the right bottle", task: {action: pick_up, interaction: bottle-2, relation: lifted, goal: null}}
- {scene: bottles-23, text: "Put the cup next to the larger bottle", task: {action: place, interaction: cup-1, relation: next_to, goal: bottle-2}}
- {scene: bottles-23, text: "I'm thirsty, grab the blue water bottle", task: {action: pick_up, interaction: bottle-2, relation: lifted, goal: null}}
- {scene: bottles-23, text: "Put the cup to the right of the green bottle", task: {action: place, interaction: cup-1, relation: right_of, goal: bottle-1}}
# --- mugs-24: mug-1 (red, right, front, smaller), mug-2 (blue, left, back, bigger), plate-1, spoon-1, marker-1
- {scene: mugs-24, text: "Set the big mug down on the plate", task: {action: place, interaction: mug-2, relation: "on", goal: plate-1}}
- {scene: mugs-24, text: "Drop the spoon into the small mug", task: {action: place, interaction: spoon-1, relation: in, goal: mug-1}}
- {scene: mugs-24, text: "Put the marker behind the larger of the two mugs", task: {action: place, interaction: marker-1, relation: behind, goal: mug-2}}
- {scene: mugs-24, text: "I want coffee, pick up the red coffee mug", task: {action: pick_up, interaction: mug-1, relation: lifted, goal: null}}
- {scene: mugs-24, text: "Move the front mug next to the plate", task: {action: place, interaction: mug-1, relation: next_to, goal: plate-1}}
- {scene: mugs-24, text: "Push the blue mug to the left of the marker", task: {action: push, interaction: mug-2, relation: left_of, goal: marker-1}}
- {scene: mugs-24, text: "Put the spoon in the left mug", task: {action: place, interaction: spoon-1, relation: in, goal: mug-2}}
- {scene: mugs-24, text: "Put the marker in the right mug", task: {action: place, interaction: marker-1, relation: in, goal: mug-1}}
- {scene: mugs-24, text: "Slide the plate in front of the blue mug", task: {action: push, interaction: plate-1, relation: in_front_of, goal: mug-2}}
- {scene: mugs-24, text: "Lift the smaller mug", task: {action: pick_up, interaction: mug-1, relation: lifted, goal: null}}
# --- cans-25: can-1 (red, left, front), can-2 (silver, right, back), bowl-1, tray-1, sponge-1 --
- {scene: cans-25, text: "Could you put the red soda can onto the tray", task: {action: place, interaction: can-1, relation: "on", goal: tray-1}}
- {scene: cans-25, text: "Set the silver can by the bowl", task: {action: place, interaction: can-2, relation: next_to, goal: bowl-1}}
- {scene: cans-25, text: "Drop the yellow sponge in the bowl", task: {action: place, interaction: sponge-1, relation: in, goal: bowl-1}}
- {scene: cans-25, text: "Pick up the left can", task: {action: pick_up, interaction: can-1, relation: lifted, goal: null}}
- {scene: cans-25, text: "Push the can on the right behind the bowl", task: {action: push, interaction: can-2, relation: behind, goal: bowl-1}}
- {scene: cans-25, text: "Move the front can next to the sponge", task: {action: place, interaction: can-1, relation: next_to, goal: sponge-1}}
- {scene: cans-25, text: "Put the sponge to the right of the silver can", task: {action: place, interaction: sponge-1, relation: right_of, goal: can-2}}
- {scene: cans-25, text: "Slide the red can behind the tray", task: {action: push, interaction: can-1, relation: behind, goal: tray-1}}
- {scene: cans-25, text: "Onto the tray, put the far can", task: {action: place, interaction: can-2, relation: "on", goal: tray-1}}
# --- jar-26: spoon-1, jar-1 (orange), mug-1 (white), cup-1 (blue) ----------------------------
- {scene: jar-26, text: "Rest the spoon next to the jar", task: {action: place, interaction: spoon-1, relation: next_to, goal: jar-1}}
- {scene: jar-26, text: "Move the jam jar to the right of the mug", task: {action: place, interaction: jar-1, relation: right_of, goal: mug-1}}
- {scene: jar-26, text: "Lift the blue cup up", task: {action: pick_up, interaction: cup-1, relation: lifted, goal: null}}
- {scene: jar-26, text: "Put the spoon in the mug", task: {action: place, interaction: spoon-1, relation: in, goal: mug-1}}
- {scene: jar-26, text: "Put the spoon inside the cup", task: {action: place, interaction: spoon-1, relation: in, goal: cup-1}}
- {scene: jar-26, text: "Push the mug behind the jar", task: {action: push, interaction: mug-1, relation: behind, goal: jar-1}}
- {scene: jar-26, text: "Place the cup in front of the mug", task: {action: place, interaction: cup-1, relation: in_front_of, goal: mug-1}}
# --- desk-27: marker-1 (blue), remote-1 (black), cup-1 (white), bin-1 (grey) -----------------
- {scene: desk-27, text: "Pop the blue marker in the cup", task: {action: place, interaction: marker-1, relation: in, goal: cup-1}}
- {scene: desk-27, text: "Put the clicker away in the bin", task: {action: place, interaction: remote-1, relation: in, goal: bin-1}}
- {scene: desk-27, text: "Can you grab the felt-tip pen?", task: {action: pick_up, interaction: marker-1, relation: lifted, goal: null}}
- {scene: desk-27, text: "Put the cup next to the bin", task: {action: place, interaction: cup-1, relation: next_to, goal: bin-1}}
- {scene: desk-27, text: "Push the bin to the left of the cup", task: {action: push, interaction: bin-1, relation: left_of, goal: cup-1}}
- {scene: desk-27, text: "Put the remote behind the cup", task: {action: place, interaction: remote-1, relation: behind, goal: cup-1}}
# --- sink-28: sponge-1 (green), plate-1 (white), spatula-1, knife-1, bowl-1 (white) -----------
- {scene: sink-28, text: "Leave the sponge on the plate to dry", task: {action: place, interaction: sponge-1, relation: "on", goal: plate-1}}
- {scene: sink-28, text: "Put the spatula to the right of the white bowl", task: {action: place, interaction: spatula-1, relation: right_of, goal: bowl-1}}
- {scene: sink-28, text: "Carefully pick up the knife", task: {action: pick_up, interaction: knife-1, relation: lifted, goal: null}}
- {scene: sink-28, text: "Put the knife in the bowl", task: {action: place, interaction: knife-1, relation: in, goal: bowl-1}}
- {scene: sink-28, text: "Slide the bowl next to the sponge", task: {action: push, interaction: bowl-1, relation: next_to, goal: sponge-1}}
- {scene: sink-28, text: "Set the spatula on top of the plate", task: {action: place, interaction: spatula-1, relation: "on", goal: plate-1}}
# --- blocks-29: block-1 (red, rightmost), block-2 (blue, back), block-3 (green, leftmost, front), tray-1, bowl-1
- {scene: blocks-29, text: "Stack the red cube on the tray", task: {action: place, interaction: block-1, relation: "on", goal: tray-1}}
- {scene: blocks-29, text: "Drop the blue block into the bowl", task: {action: place, interaction: block-2, relation: in, goal: bowl-1}}
- {scene: blocks-29, text: "Nudge the green one to the left of the tray", task: {action: push, interaction: block-3, relation: left_of, goal: tray-1}}
- {scene: blocks-29, text: "Pick up the rightmost block", task: {action: pick_up, interaction: block-1, relation: lifted, goal: null}}
- {scene: blocks-29, text: "Put the leftmost block in the bowl", task: {action: place, interaction: block-3, relation: in, goal: bowl-1}}
- {scene: blocks-29, text: "Move the front block next to the bowl", task: {action: place, interaction: block-3, relation: next_to, goal: bowl-1}}
- {scene: blocks-29, text: "Put the block at the back onto the tray", task: {action: place, interaction: block-2, relation: "on", goal: tray-1}}
- {scene: blocks-29, text: "Put the red block next to the green block", task: {action: place, interaction: block-1, relation: next_to, goal: block-3}}
- {scene: blocks-29, text: "Slide the blue cube behind the bowl", task: {action: push, interaction: block-2, relation: behind, goal: bowl-1}}
- {scene: blocks-29, text: "Lift the green block", task: {action: pick_up, interaction: block-3, relation: lifted, goal: null}}
- {scene: blocks-29, text: "Into the bowl, drop the red block", task: {action: place, interaction: block-1, relation: in, goal: bowl-1}}
# --- living-30: remote-1 (black), banana-1, orange-1, tray-1 (black), jar-1 (red), bottle-1 (green)
- {scene: living-30, text: "Could you leave the remote by the bottle?", task: {action: place, interaction: remote-1, relation: next_to, goal: bottle-1}}
- {scene: living-30, text: "I'm peckish, put the banana on the tray", task: {action: place, interaction: banana-1, relation: "on", goal: tray-1}}
- {scene: living-30, text: "Move the jar in behind the orange", task: {action: place, interaction: jar-1, relation: behind, goal: orange-1}}
- {scene: living-30, text: "grab the TV remote", task: {action: pick_up, interaction: remote-1, relation: lifted, goal: null}}
- {scene: living-30, text: "Put the orange on the tray", task: {action: place, interaction: orange-1, relation: "on", goal: tray-1}}
- {scene: living-30, text: "Push the bottle to the left of the banana", task: {action: push, interaction: bottle-1, relation: left_of, goal: banana-1}}
- {scene: living-30, text: "Put the jar in front of the tray", task: {action: place, interaction: jar-1, relation: in_front_of, goal: tray-1}}
# --- more everyday phrasings -----------------------------------------------------------------
- {scene: kitchen-01, text: "Mind putting the banana next to the apple?", task: {action: place, interaction: banana-1, relation: next_to, goal: apple-1}}
- {scene: kitchen-03, text: "Please, the spoon goes in the red mug", task: {action: place, interaction: spoon-1, relation: in, goal: mug-1}}
- {scene: fruit-12, text: "Um, put the orange on the plate", task: {action: place, interaction: orange-1, relation: "on", goal: plate-1}}
- {scene: sink-09, text: "Can you put the sponge next to the bowl so I can wash it?", task: {action: place, interaction: sponge-1, relation: next_to, goal: bowl-1}}
- {scene: pantry-10, text: "Put the jar to the right of the can, thanks!", task: {action: place, interaction: jar-1, relation: right_of, goal: can-1}}
- {scene: desk-08, text: "Would you please move the block to the tray", task: {action: place, interaction: block-1, relation: "on", goal: tray-1}}
- {scene: cutlery-15, text: "Put the spoon in the bin please, we're done with it", task: {action: place, interaction: spoon-1, relation: in, goal: bin-1}}
- {scene: mugs-24, text: "Push the marker in front of the plate", task: {action: push, interaction: marker-1, relation: in_front_of, goal: plate-1}}
- {scene: cans-25, text: "Next to the tray, set the sponge", task: {action: place, interaction: sponge-1, relation: next_to, goal: tray-1}}
- {scene: bottles-23, text: "Lift the cup up off the table", task: {action: pick_up, interaction: cup-1, relation: lifted, goal: null}}
- {scene: tray-18, text: "Place the cereal to the left of the bottle", task: {action: place, interaction: cereal_box-1, relation: left_of, goal: bottle-1}}
- {scene: living-30, text: "Hide the jar behind the tray", task: {action: place, interaction: jar-1, relation: behind, goal: tray-1}}
# --- written after the first round of parser changes and measured before any further change
# (31/35 then; "chuck", imperative-before-gerund and "middle" were added after it) -------------
- {scene: kitchen-01, text: "Could you please take the apple and drop it on the plate?", task: {action: place, interaction: apple-1, relation: "on", goal: plate-1}}
- {scene: kitchen-01, text: "yo, shift the banana left of the plate", task: {action: push, interaction: banana-1, relation: left_of, goal: plate-1}}
- {scene: kitchen-02, text: "I'd prefer the knife to be next to the orange", task: {action: place, interaction: knife-1, relation: next_to, goal: orange-1}}
- {scene: kitchen-03, text: "Let's put the spoon on the plate", task: {action: place, interaction: spoon-1, relation: "on", goal: plate-1}}
- {scene: kitchen-04, text: "Hand me... actually just lift the red can", task: {action: pick_up, interaction: can-1, relation: lifted, goal: null}}
- {scene: kitchen-05, text: "Can the spatula go in the bowl?", task: {action: place, interaction: spatula-1, relation: in, goal: bowl-1}}
- {scene: breakfast-06, text: "Please position the cereal box to the left of the mug", task: {action: place, interaction: cereal_box-1, relation: left_of, goal: mug-1}}
- {scene: desk-07, text: "Would you move the remote control onto the... no wait, next to the block", task: {action: place, interaction: remote-1, relation: next_to, goal: block-1}}
- {scene: desk-08, text: "Put that yellow sponge on top of the tray for me", task: {action: place, interaction: sponge-1, relation: "on", goal: tray-1}}
- {scene: pantry-10, text: "Gently push the jar in front of the cereal box", task: {action: push, interaction: jar-1, relation: in_front_of, goal: cereal_box-1}}
- {scene: pantry-11, text: "The apple belongs in the bin", task: {action: place, interaction: apple-1, relation: in, goal: bin-1}}
- {scene: sink-09, text: "Pop the sponge onto the plate, will you?", task: {action: place, interaction: sponge-1, relation: "on", goal: plate-1}}
- {scene: fruit-12, text: "Carefully place the banana inside the bowl", task: {action: place, interaction: banana-1, relation: in, goal: bowl-1}}
- {scene: fruit-13, text: "Tuck the knife behind the mug", task: {action: place, interaction: knife-1, relation: behind, goal: mug-1}}
- {scene: cutlery-14, text: "I'm setting the table, lay the knife beside the plate", task: {action: place, interaction: knife-1, relation: next_to, goal: plate-1}}
- {scene: cutlery-15, text: "Scoot the can over to the right of the bin", task: {action: push, interaction: can-1, relation: right_of, goal: bin-1}}
- {scene: dish-16, text: "Please pick the plate up", task: {action: pick_up, interaction: plate-1, relation: lifted, goal: null}}
- {scene: dish-17, text: "Stick the red mug on the blue plate", task: {action: place, interaction: mug-1, relation: "on", goal: plate-1}}
- {scene: tray-18, text: "Could you hoist the bottle?", task: {action: pick_up, interaction: bottle-1, relation: lifted, goal: null}}
- {scene: tray-19, text: "Put the marker down next to the plate", task: {action: place, interaction: marker-1, relation: next_to, goal: plate-1}}
- {scene: bin-20, text: "The remote should go behind the cereal box", task: {action: place, interaction: remote-1, relation: behind, goal: cereal_box-1}}
- {scene: bin-21, text: "Put the yellow cube inside the white bin", task: {action: place, interaction: block-1, relation: in, goal: bin-1}}
- {scene: box-22, text: "Slide the box of cereal behind the apple", task: {action: push, interaction: cereal_box-1, relation: behind, goal: apple-1}}
- {scene: bottles-23, text: "Put the bottle on the left next to the tray", task: {action: place, interaction: bottle-1, relation: next_to, goal: tray-1}}
- {scene: bottles-23, text: "Grab the tall bottle", task: {action: pick_up, interaction: bottle-2, relation: lifted, goal: null}}
- {scene: mugs-24, text: "Set the spoon beside the mug nearest to me", task: {action: place, interaction: spoon-1, relation: next_to, goal: mug-1}}
- {scene: mugs-24, text: "Place the marker inside the larger mug", task: {action: place, interaction: marker-1, relation: in, goal: mug-2}}
- {scene: cans-25, text: "Push the silver one behind the tray", task: {action: push, interaction: can-2, relation: behind, goal: tray-1}}
- {scene: cans-25, text: "Put the can on the left into the bowl", task: {action: place, interaction: can-1, relation: in, goal: bowl-1}}
- {scene: jar-26, text: "I'd like the mug next to the jar please", task: {action: place, interaction: mug-1, relation: next_to, goal: jar-1}}
- {scene: desk-27, text: "Chuck the remote in the bin", task: {action: place, interaction: remote-1, relation: in, goal: bin-1}}
- {scene: sink-28, text: "Drop the knife into the white bowl", task: {action: place, interaction: knife-1, relation: in, goal: bowl-1}}
- {scene: blocks-29, text: "Put the middle block on the tray", task: {action: place, interaction: block-2, relation: "on", goal: tray-1}}
- {scene: blocks-29, text: "Put the blue block to the right of the red block", task: {action: place, interaction: block-2, relation: right_of, goal: block-1}}
- {scene: living-30, text: "Move the orange over by the remote", task: {action: place, interaction: orange-1, relation: next_to, goal: remote-1}}
