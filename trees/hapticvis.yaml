# yaml-language-server: $schema=../.tines/tree.schema.json
# HapticVisualNet pipeline, classifier inputs: both. Run with the sim:
#   tines run trees/hapticvis.yaml --config config/sim.yaml --simulated-time [--plate ...] [--seed N]
main: clear_plate
include: [common/acquire.yaml]
plugins: [skills, learned]
trees:
  attempt:
    Sequence:
      - SubTree: { tree: prepare, _autoremap: true }
      - SubTree: { tree: probe, _autoremap: true }
      - Classify:
          image: "{image}"
          haptic: "{force_window}"
          model: ../models/hapticvisualnet.onnx
          inputs: both
          # Inference inside the tick: a simulated-time run stays reproducible (a worker's
          # wall-clock time would decide how many ticks it spans). Lower it on a robot.
          inline_below_ms: 1000.0
          primitive: "{primitive}"
          p_vertical: "{p_vertical}"
          p_angled: "{p_angled}"
      - Log: { message: "p_vertical", value: "{p_vertical}" }
      - Log: { message: "p_angled", value: "{p_angled}" }
      - SubTree: { tree: execute, _autoremap: true }
