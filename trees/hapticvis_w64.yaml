# yaml-language-server: $schema=../.tines/tree.schema.json
# HapticVisualNet at the paper's full width (ResNet-18, width 64), static int8, pipelined:
# Probe takes the post-contact image at contact (the window's first sample) and Classify,
# ticked beside it, runs the image encoder while the 26 force samples arrive; only the
# haptic branch and the head run after the window. The overlap needs ticks inside the
# 26 ms window (--rate 1000; at the default 20 Hz about half the probes see contact and
# the full window on the same tick, and the image is then taken with the window). Run with
# the sim:
#   tines run trees/hapticvis_w64.yaml --config config/sim.yaml --simulated-time --rate 1000 [--plate ...] [--seed N]
# The model: tools/train/full_width.sh (trained on the recording of 16 Dec 2026, 1180
# probes; held-out figures in the README's Learning section). For the width-16 model or
# the whole network after the window, trees/hapticvis.yaml.
main: clear_plate
include: [common/acquire.yaml]
plugins: [skills, learned]
trees:
  attempt:
    Sequence:
      - SubTree: { tree: prepare, _autoremap: true }
      # Classify waits for a fresh image and window: the last attempt's must not serve.
      - UnsetBlackboard: { key: image }
      - UnsetBlackboard: { key: force_window }
      - Parallel:
          children:
            - Probe: { pose: "{pose}", force_window: "{force_window}", image: "{image}", contact_z: "{contact_z}", peak_force: "{peak_force}", image_at: contact }
            - Classify:
                image: "{image}"
                haptic: "{force_window}"
                image_model: ../models/hapticvisualnet_w64_int8_image.onnx
                model: ../models/hapticvisualnet_w64_int8_head.onnx
                inputs: both
                # The probe's approach and window take well under this.
                wait_s: 10.0
                # Inference inside the tick: a simulated-time run stays reproducible (a
                # worker's wall-clock time would decide how many ticks it spans), and in
                # real time the encoder then runs in the contact tick, on the loop's own
                # core, still inside the window (measured fastest on 2 shared cores:
                # README, Performance). 2.0 (the default) puts it on a worker instead.
                inline_below_ms: 1000.0
                primitive: "{primitive}"
                p_vertical: "{p_vertical}"
                p_angled: "{p_angled}"
      - Log: { message: "force window", value: "{force_window}" }
      - Log: { message: "p_vertical", value: "{p_vertical}" }
      - Log: { message: "p_angled", value: "{p_angled}" }
      - SubTree: { tree: execute, _autoremap: true }
