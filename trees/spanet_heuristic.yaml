# yaml-language-server: $schema=../.tines/tree.schema.json
# NOT SPANet: a hand-written stand-in kept for comparison. Open loop, no probe; a brightness
# and saturation rule (SpanetChoose) picks one of SPANet's 6 primitives from the item's
# overhead appearance, Skewer runs it. The learned SPANet is trees/spanet.yaml. Run with:
#   tines run trees/spanet_heuristic.yaml --config config/sim.yaml --simulated-time
main: clear_plate
include: [common/acquire.yaml]
plugins: [skills]
trees:
  attempt:
    Sequence:
      - SubTree: { tree: prepare, _autoremap: true }
      - SpanetChoose: { item: "{item}", primitive: "{primitive}" }
      - SubTree: { tree: execute, _autoremap: true }
