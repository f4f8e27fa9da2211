# SPANet baseline (Feng et al. 2019), as the HapticVisualNet paper ran it: open loop, no
# probe. The fork parks out of the overhead camera's view, ItemCrop cuts the item out of the
# overhead frame (144×144), the learned SPANet scores its 6 primitives (vertical_0/90,
# tilted_vertical_0/90, tilted_angled_0/90) and the best one runs, after the same servoing
# as the other methods. The model was trained on primitives tried in the world
# (trees/collect_spanet.yaml, tools/train/train_spanet.py). Run with the sim:
#   tines run trees/spanet.yaml --config config/sim.yaml --simulated-time [--plate ...] [--seed N]
# The hand-written stand-in it replaces: trees/spanet_heuristic.yaml.
main: clear_plate
include: [common/acquire.yaml]
plugins: [skills, learned]
trees:
  attempt:
    Sequence:
      # After a failed attempt the fork hovers over the item: clear the camera's view.
      - SubTree: { tree: park, _autoremap: true }
      - ItemCrop: { item: "{item}", image: "{item_image}" }
      - Spanet:
          image: "{item_image}"
          model: ../models/spanet.onnx
          # Inference inside the tick: a simulated-time run stays reproducible.
          inline_below_ms: 1000.0
          primitive: "{primitive}"
          scores: "{spanet_scores}"
      - Log: { message: "SPANet scores", value: "{spanet_scores}" }
      - SubTree: { tree: prepare, _autoremap: true }
      - SubTree: { tree: execute, _autoremap: true }
