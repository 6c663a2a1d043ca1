"""The training stage: turns the data engine's datasets (``datagen/``) into the weights that
methods and baselines load.

It sits above ``datagen/``, ``methods/`` and ``baselines/`` and may import all three; nothing in
``methods/`` or ``baselines/`` imports it (a method sees only its weights files).

- :mod:`.photohoi`: PhotoHOI's contact and grasp priors (``photohoi-bench train``), their model
  cards; :mod:`.photohoi_data` reads a dataset into training arrays; :mod:`.photohoi_evaluate`
  scores several weights files on one held-out split;
- :mod:`.baselines`: the three learned reference baselines (``baselines/reference``).
"""
