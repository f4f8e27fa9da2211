# yaml-language-server: $schema=../.tines/tree.schema.json
# SPANet-style open-loop baseline: no probe; a heuristic picks one of 6 primitives from the
# item's overhead appearance (SpanetChoose), Skewer runs it. Run with the sim:
#   tines run trees/spanet.yaml --config config/sim.yaml --simulated-time
main: clear_plate
include: [common/acquire.yaml]
plugins: [skills]
trees:
  attempt:
    Sequence:
      - SubTree: { tree: prepare, _autoremap: true }
      - SpanetChoose: { item: "{item}", primitive: "{primitive}" }
      - SubTree: { tree: execute, _autoremap: true }
