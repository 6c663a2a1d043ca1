# Held-out paraphrase set for the offline instruction parser (issue 20, part 7).
#
# Written in one sitting BEFORE the parser was changed for issue 20, and never used to tune it:
# the parser's lexicon and rules were developed against paraphrases.yaml, the unit tests of
# tests/test_parse_robust.py and the issue's own examples only. Do not add entries that were
# written after looking at the parser's misses here (that would make the figure a training
# score). The figure is reported by tests/test_parse_paraphrases.py::test_heldout_accuracy.
#
# The kinds the issue names, one tag per entry (several kinds may meet in one entry; the tag is
# the main one):
#   synonym   - a name across kinds or a near-synonym not in the object library ("the cup" for
#               the only mug, "the trash can" for the bin, "the pen" for the marker)
#   attribute - a reference by colour or size alone ("the yellow one", "the big bottle")
#   category  - a reference by category ("my fruit", "the utensil", "the toy")
#   verbless  - no action verb ("spoon in the bowl", "X should go before Y", "tidy up: X in Y")
#   control   - an exact name where a near-synonym would be wrong ("the cup" with a cup AND a mug)
# Ground truth in the scene's instance ids (scenes/<scene>.yaml); a verbless request is `place`.
# Camera facts used: bottles-23 bottle-2 (blue) is bigger; mugs-24 mug-2 (blue) is bigger.

# --- bin-20: bin-1 grey, cereal_box-1 yellow, sponge-1 pink, remote-1 black ------------------
- {scene: bin-20, kind: verbless, text: "Clean-up time. The pink thing goes in the garbage can.", task: {action: place, interaction: sponge-1, relation: in, goal: bin-1}}
- {scene: bin-20, kind: verbless, text: "remote before the bin please", task: {action: place, interaction: remote-1, relation: in_front_of, goal: bin-1}}
- {scene: bin-20, kind: synonym, text: "Shove the wastebasket so it's right of the yellow box", task: {action: push, interaction: bin-1, relation: right_of, goal: cereal_box-1}}
- {scene: bin-20, kind: verbless, text: "The TV controller should sit in front of the bin.", task: {action: place, interaction: remote-1, relation: in_front_of, goal: bin-1}}
# --- bin-21: bin-1 white, block-1 yellow, jar-1 red, cup-1 green -----------------------------
- {scene: bin-21, kind: verbless, text: "cube in the basket", task: {action: place, interaction: block-1, relation: in, goal: bin-1}}
- {scene: bin-21, kind: attribute, text: "the yellow one goes into the bin", task: {action: place, interaction: block-1, relation: in, goal: bin-1}}
- {scene: bin-21, kind: synonym, text: "Green glass to the left of the jar, please", task: {action: place, interaction: cup-1, relation: left_of, goal: jar-1}}
- {scene: bin-21, kind: category, text: "my toy belongs in the bin", task: {action: place, interaction: block-1, relation: in, goal: bin-1}}
# --- blocks-29: block-1 red, block-2 blue, block-3 green, tray-1 brown, bowl-1 white ----------
- {scene: blocks-29, kind: verbless, text: "red cube on the tray", task: {action: place, interaction: block-1, relation: "on", goal: tray-1}}
- {scene: blocks-29, kind: synonym, text: "the blue brick should go in the bowl", task: {action: place, interaction: block-2, relation: in, goal: bowl-1}}
- {scene: blocks-29, kind: category, text: "Nudge the green toy left of the tray", task: {action: push, interaction: block-3, relation: left_of, goal: tray-1}}
- {scene: blocks-29, kind: attribute, text: "I'd like the blue one in the white dish", task: {action: place, interaction: block-2, relation: in, goal: bowl-1}}
- {scene: blocks-29, kind: attribute, text: "Put the brown thing next to the bowl", task: {action: place, interaction: tray-1, relation: next_to, goal: bowl-1}}
# --- bottles-23: bottle-1 green small, bottle-2 blue big, cup-1 white, tray-1 brown -----------
- {scene: bottles-23, kind: synonym, text: "the green flask beside the cup", task: {action: place, interaction: bottle-1, relation: next_to, goal: cup-1}}
- {scene: bottles-23, kind: attribute, text: "Big bottle onto the tray.", task: {action: place, interaction: bottle-2, relation: "on", goal: tray-1}}
- {scene: bottles-23, kind: synonym, text: "Grab the glass", task: {action: pick_up, interaction: cup-1, relation: lifted, goal: null}}
- {scene: bottles-23, kind: attribute, text: "Could you lift the white one?", task: {action: pick_up, interaction: cup-1, relation: lifted, goal: null}}
- {scene: bottles-23, kind: category, text: "the blue drink goes on the tray", task: {action: place, interaction: bottle-2, relation: "on", goal: tray-1}}
# --- box-22: cereal_box-1 blue, bowl-1 white, plate-1 white, apple-1 green -------------------
- {scene: box-22, kind: synonym, text: "Shove the cereal packet left of the plate", task: {action: push, interaction: cereal_box-1, relation: left_of, goal: plate-1}}
- {scene: box-22, kind: category, text: "Hungry! Fruit on the plate, please.", task: {action: place, interaction: apple-1, relation: "on", goal: plate-1}}
- {scene: box-22, kind: synonym, text: "the bowl ought to go in front of the box", task: {action: place, interaction: bowl-1, relation: in_front_of, goal: cereal_box-1}}
- {scene: box-22, kind: attribute, text: "Set the green one on the plate", task: {action: place, interaction: apple-1, relation: "on", goal: plate-1}}
- {scene: box-22, kind: verbless, text: "the bowl before the blue box", task: {action: place, interaction: bowl-1, relation: in_front_of, goal: cereal_box-1}}
# --- breakfast-06: cereal_box-1 yellow, bowl-1 white, spoon-1 silver, mug-1 blue, banana-1 yellow
- {scene: breakfast-06, kind: verbless, text: "spoon into the bowl", task: {action: place, interaction: spoon-1, relation: in, goal: bowl-1}}
- {scene: breakfast-06, kind: synonym, text: "Could you put the teaspoon in the cup?", task: {action: place, interaction: spoon-1, relation: in, goal: mug-1}}
- {scene: breakfast-06, kind: category, text: "the fruit should go next to the cereal", task: {action: place, interaction: banana-1, relation: next_to, goal: cereal_box-1}}
- {scene: breakfast-06, kind: synonym, text: "Pick up the blue cup", task: {action: pick_up, interaction: mug-1, relation: lifted, goal: null}}
- {scene: breakfast-06, kind: synonym, text: "Slide the yellow box behind the bowl", task: {action: push, interaction: cereal_box-1, relation: behind, goal: bowl-1}}
# --- cans-25: can-1 red, can-2 silver, bowl-1 white, tray-1 brown, sponge-1 yellow -----------
- {scene: cans-25, kind: synonym, text: "red tin on the tray", task: {action: place, interaction: can-1, relation: "on", goal: tray-1}}
- {scene: cans-25, kind: synonym, text: "the silver soda goes by the bowl", task: {action: place, interaction: can-2, relation: next_to, goal: bowl-1}}
- {scene: cans-25, kind: attribute, text: "the yellow one belongs in the bowl", task: {action: place, interaction: sponge-1, relation: in, goal: bowl-1}}
- {scene: cans-25, kind: synonym, text: "I want the scrubber in the bowl", task: {action: place, interaction: sponge-1, relation: in, goal: bowl-1}}
# --- cutlery-14: knife-1 silver, spoon-1 silver, plate-1 white, bowl-1 blue, cup-1 red --------
- {scene: cutlery-14, kind: verbless, text: "knife on the dish", task: {action: place, interaction: knife-1, relation: "on", goal: plate-1}}
- {scene: cutlery-14, kind: synonym, text: "the spoon should go in the red mug", task: {action: place, interaction: spoon-1, relation: in, goal: cup-1}}
- {scene: cutlery-14, kind: synonym, text: "Move the blue dish behind the plate", task: {action: place, interaction: bowl-1, relation: behind, goal: plate-1}}
- {scene: cutlery-14, kind: verbless, text: "Can you fetch the knife?", task: {action: pick_up, interaction: knife-1, relation: lifted, goal: null}}
# --- cutlery-15: spatula-1 black, spoon-1 silver, bin-1 white, tray-1 brown, can-1 green ------
- {scene: cutlery-15, kind: synonym, text: "spatula in the trash can", task: {action: place, interaction: spatula-1, relation: in, goal: bin-1}}
- {scene: cutlery-15, kind: synonym, text: "the spoon should go on the platter", task: {action: place, interaction: spoon-1, relation: "on", goal: tray-1}}
- {scene: cutlery-15, kind: category, text: "Lift the black utensil", task: {action: pick_up, interaction: spatula-1, relation: lifted, goal: null}}
- {scene: cutlery-15, kind: category, text: "The silver utensil onto the tray, please", task: {action: place, interaction: spoon-1, relation: "on", goal: tray-1}}
# --- desk-07: marker-1 black, remote-1 black, mug-1 white, block-1 red -----------------------
- {scene: desk-07, kind: synonym, text: "pen in the cup", task: {action: place, interaction: marker-1, relation: in, goal: mug-1}}
- {scene: desk-07, kind: verbless, text: "the clicker should go before the mug", task: {action: place, interaction: remote-1, relation: in_front_of, goal: mug-1}}
- {scene: desk-07, kind: attribute, text: "Pick up the red one", task: {action: pick_up, interaction: block-1, relation: lifted, goal: null}}
- {scene: desk-07, kind: category, text: "Grab the toy", task: {action: pick_up, interaction: block-1, relation: lifted, goal: null}}
# --- desk-08: remote-1 grey, tray-1 brown, sponge-1 yellow, block-1 green --------------------
- {scene: desk-08, kind: synonym, text: "the controller on the tray", task: {action: place, interaction: remote-1, relation: "on", goal: tray-1}}
- {scene: desk-08, kind: attribute, text: "push the green one to the right of the tray", task: {action: push, interaction: block-1, relation: right_of, goal: tray-1}}
- {scene: desk-08, kind: attribute, text: "yellow thing next to the remote", task: {action: place, interaction: sponge-1, relation: next_to, goal: remote-1}}
# --- desk-27: marker-1 blue, remote-1 black, cup-1 white, bin-1 grey -------------------------
- {scene: desk-27, kind: synonym, text: "the blue pen belongs in the mug", task: {action: place, interaction: marker-1, relation: in, goal: cup-1}}
- {scene: desk-27, kind: synonym, text: "remote control in the trash", task: {action: place, interaction: remote-1, relation: in, goal: bin-1}}
- {scene: desk-27, kind: synonym, text: "Lift the highlighter", task: {action: pick_up, interaction: marker-1, relation: lifted, goal: null}}
# --- dish-16: plate-1 white, tray-1 brown, cup-1 white, sponge-1 yellow ----------------------
- {scene: dish-16, kind: verbless, text: "plate onto the tray", task: {action: place, interaction: plate-1, relation: "on", goal: tray-1}}
- {scene: dish-16, kind: synonym, text: "the sponge should go in front of the mug", task: {action: place, interaction: sponge-1, relation: in_front_of, goal: cup-1}}
- {scene: dish-16, kind: synonym, text: "Put the glass on the dish", task: {action: place, interaction: cup-1, relation: "on", goal: plate-1}}
# --- dish-17: plate-1 blue, bin-1 grey, bowl-1 white, mug-1 red ------------------------------
- {scene: dish-17, kind: verbless, text: "Blue plate next to the garbage bin", task: {action: place, interaction: plate-1, relation: next_to, goal: bin-1}}
- {scene: dish-17, kind: synonym, text: "the red cup goes in the bin", task: {action: place, interaction: mug-1, relation: in, goal: bin-1}}
- {scene: dish-17, kind: synonym, text: "Slide the white dish left of the plate", task: {action: push, interaction: bowl-1, relation: left_of, goal: plate-1}}
# --- fruit-12: orange-1 orange, banana-1 yellow, apple-1 red, bowl-1 white, plate-1 white ----
- {scene: fruit-12, kind: category, text: "the orange fruit in the bowl", task: {action: place, interaction: orange-1, relation: in, goal: bowl-1}}
- {scene: fruit-12, kind: category, text: "I'm peckish, put my fruit on the plate, the yellow one", task: {action: place, interaction: banana-1, relation: "on", goal: plate-1}}
- {scene: fruit-12, kind: category, text: "the red fruit should go to the right of the bowl", task: {action: place, interaction: apple-1, relation: right_of, goal: bowl-1}}
- {scene: fruit-12, kind: verbless, text: "Banana onto the dish", task: {action: place, interaction: banana-1, relation: "on", goal: plate-1}}
# --- fruit-13: orange-1 orange, tray-1 black, mug-1 green, knife-1 silver ---------------------
- {scene: fruit-13, kind: category, text: "the fruit on the tray", task: {action: place, interaction: orange-1, relation: "on", goal: tray-1}}
- {scene: fruit-13, kind: synonym, text: "knife beside the green cup", task: {action: place, interaction: knife-1, relation: next_to, goal: mug-1}}
- {scene: fruit-13, kind: category, text: "Grab the fruit", task: {action: pick_up, interaction: orange-1, relation: lifted, goal: null}}
# --- jar-26: spoon-1 silver, jar-1 orange, mug-1 white, cup-1 blue ---------------------------
- {scene: jar-26, kind: verbless, text: "the spoon should go next to the jar", task: {action: place, interaction: spoon-1, relation: next_to, goal: jar-1}}
- {scene: jar-26, kind: control, text: "orange jar right of the mug", task: {action: place, interaction: jar-1, relation: right_of, goal: mug-1}}
- {scene: jar-26, kind: synonym, text: "Lift the blue glass", task: {action: pick_up, interaction: cup-1, relation: lifted, goal: null}}
- {scene: jar-26, kind: control, text: "Put the spoon in the cup", task: {action: place, interaction: spoon-1, relation: in, goal: cup-1}}
# --- kitchen-01: banana-1 yellow, plate-1 white, mug-1 red, apple-1 red ----------------------
- {scene: kitchen-01, kind: category, text: "I'm hungry - the yellow fruit on the plate please", task: {action: place, interaction: banana-1, relation: "on", goal: plate-1}}
- {scene: kitchen-01, kind: synonym, text: "apple next to the cup", task: {action: place, interaction: apple-1, relation: next_to, goal: mug-1}}
- {scene: kitchen-01, kind: synonym, text: "Pick up the coffee cup", task: {action: pick_up, interaction: mug-1, relation: lifted, goal: null}}
# --- kitchen-02: apple-1 green, bowl-1 blue, orange-1 orange, knife-1 silver ------------------
- {scene: kitchen-02, kind: category, text: "green fruit into the bowl", task: {action: place, interaction: apple-1, relation: in, goal: bowl-1}}
- {scene: kitchen-02, kind: verbless, text: "the orange should go to the left of the bowl", task: {action: place, interaction: orange-1, relation: left_of, goal: bowl-1}}
- {scene: kitchen-02, kind: category, text: "Grab the cutlery", task: {action: pick_up, interaction: knife-1, relation: lifted, goal: null}}
# --- kitchen-03: mug-1 red, cup-1 white, spoon-1 silver, plate-1 white -----------------------
- {scene: kitchen-03, kind: attribute, text: "spoon in the red one", task: {action: place, interaction: spoon-1, relation: in, goal: mug-1}}
- {scene: kitchen-03, kind: control, text: "the white cup goes on the plate", task: {action: place, interaction: cup-1, relation: "on", goal: plate-1}}
- {scene: kitchen-03, kind: verbless, text: "the red mug should go right of the plate", task: {action: place, interaction: mug-1, relation: right_of, goal: plate-1}}
# --- kitchen-04: bottle-1 green, cup-1 blue, tray-1 brown, can-1 red -------------------------
- {scene: kitchen-04, kind: verbless, text: "Thirsty! The bottle on the tray, please.", task: {action: place, interaction: bottle-1, relation: "on", goal: tray-1}}
- {scene: kitchen-04, kind: synonym, text: "soda next to the blue mug", task: {action: place, interaction: can-1, relation: next_to, goal: cup-1}}
- {scene: kitchen-04, kind: attribute, text: "Lift the green one", task: {action: pick_up, interaction: bottle-1, relation: lifted, goal: null}}
# --- kitchen-05: can-1 silver, bowl-1 white, spatula-1 black, plate-1 white ------------------
- {scene: kitchen-05, kind: synonym, text: "the tin should go in front of the bowl", task: {action: place, interaction: can-1, relation: in_front_of, goal: bowl-1}}
- {scene: kitchen-05, kind: verbless, text: "spatula onto the plate", task: {action: place, interaction: spatula-1, relation: "on", goal: plate-1}}
- {scene: kitchen-05, kind: attribute, text: "Pick up the silver one", task: {action: pick_up, interaction: can-1, relation: lifted, goal: null}}
# --- living-30: remote-1 black, banana-1 yellow, orange-1 orange, tray-1 black, jar-1 red, bottle-1 green
- {scene: living-30, kind: verbless, text: "the TV remote beside the green bottle", task: {action: place, interaction: remote-1, relation: next_to, goal: bottle-1}}
- {scene: living-30, kind: category, text: "the yellow fruit on the tray", task: {action: place, interaction: banana-1, relation: "on", goal: tray-1}}
- {scene: living-30, kind: verbless, text: "the red jar should go behind the orange", task: {action: place, interaction: jar-1, relation: behind, goal: orange-1}}
# --- mugs-24: mug-1 red small, mug-2 blue big, plate-1 white, spoon-1 silver, marker-1 black --
- {scene: mugs-24, kind: synonym, text: "the blue cup onto the plate", task: {action: place, interaction: mug-2, relation: "on", goal: plate-1}}
- {scene: mugs-24, kind: synonym, text: "spoon into the red cup", task: {action: place, interaction: spoon-1, relation: in, goal: mug-1}}
- {scene: mugs-24, kind: synonym, text: "the pen should go behind the larger mug", task: {action: place, interaction: marker-1, relation: behind, goal: mug-2}}
# --- pantry-10: jar-1 orange, can-1 red, cereal_box-1 blue, tray-1 brown ---------------------
- {scene: pantry-10, kind: verbless, text: "jar on the tray", task: {action: place, interaction: jar-1, relation: "on", goal: tray-1}}
- {scene: pantry-10, kind: synonym, text: "the red tin should go to the left of the jar", task: {action: place, interaction: can-1, relation: left_of, goal: jar-1}}
- {scene: pantry-10, kind: synonym, text: "Push the box right of the tray", task: {action: push, interaction: cereal_box-1, relation: right_of, goal: tray-1}}
# --- pantry-11: jar-1 red, bin-1 blue, bottle-1 white, apple-1 red ---------------------------
- {scene: pantry-11, kind: verbless, text: "the jar goes in the basket", task: {action: place, interaction: jar-1, relation: in, goal: bin-1}}
- {scene: pantry-11, kind: category, text: "the fruit behind the bottle", task: {action: place, interaction: apple-1, relation: behind, goal: bottle-1}}
- {scene: pantry-11, kind: control, text: "Lift the jam jar", task: {action: pick_up, interaction: jar-1, relation: lifted, goal: null}}
# --- sink-09: sponge-1 green, bowl-1 white, plate-1 white, bin-1 grey ------------------------
- {scene: sink-09, kind: attribute, text: "the green one in the trash", task: {action: place, interaction: sponge-1, relation: in, goal: bin-1}}
- {scene: sink-09, kind: verbless, text: "bowl on the plate", task: {action: place, interaction: bowl-1, relation: "on", goal: plate-1}}
- {scene: sink-09, kind: synonym, text: "Push the garbage can behind the plate", task: {action: push, interaction: bin-1, relation: behind, goal: plate-1}}
# --- sink-28: sponge-1 green, plate-1 white, spatula-1 black, knife-1 silver, bowl-1 white ----
- {scene: sink-28, kind: verbless, text: "sponge onto the plate", task: {action: place, interaction: sponge-1, relation: "on", goal: plate-1}}
- {scene: sink-28, kind: category, text: "the black utensil should go right of the bowl", task: {action: place, interaction: spatula-1, relation: right_of, goal: bowl-1}}
- {scene: sink-28, kind: attribute, text: "Lift the silver one", task: {action: pick_up, interaction: knife-1, relation: lifted, goal: null}}
# --- tray-18: tray-1 black, cereal_box-1 red, block-1 blue, bottle-1 blue --------------------
- {scene: tray-18, kind: synonym, text: "Slide the tray next to the box", task: {action: push, interaction: tray-1, relation: next_to, goal: cereal_box-1}}
- {scene: tray-18, kind: verbless, text: "the cube on the tray", task: {action: place, interaction: block-1, relation: "on", goal: tray-1}}
- {scene: tray-18, kind: synonym, text: "the flask should go behind the tray", task: {action: place, interaction: bottle-1, relation: behind, goal: tray-1}}
# --- tray-19: tray-1 brown, bin-1 blue, plate-1 white, marker-1 red --------------------------
- {scene: tray-19, kind: synonym, text: "the pen on the plate", task: {action: place, interaction: marker-1, relation: "on", goal: plate-1}}
- {scene: tray-19, kind: synonym, text: "red marker in the bucket", task: {action: place, interaction: marker-1, relation: in, goal: bin-1}}
- {scene: tray-19, kind: attribute, text: "Push the brown one to the left of the bin", task: {action: push, interaction: tray-1, relation: left_of, goal: bin-1}}
