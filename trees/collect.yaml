# yaml-language-server: $schema=../.tines/tree.schema.json
# Dataset collection: probe every item of the plate WITHOUT skewering, ask the Annotator
# for its label (hard -> vertical, soft -> angled, as the paper's annotators judged), record
# (post-contact image, 26-sample force window, label) with RecordSample, lift, and have the
# operator clear the item so the next one is probed; until Detect finds nothing.
#
#   tines collect trees/collect.yaml --config config/sim.yaml \
#       --plates config/plates/train_a.yaml,config/plates/train_b.yaml --seeds 0-29 \
#       --dataset .tines/datasets/sim_train
#
# runs it once per (plate, seed), 80/20 train/test. The run and the dataset come from the
# environment, which `tines collect` sets (trees cannot read the config's flags):
# TINES_PLATE / TINES_SEED name the run (they label the manifest lines, and let a killed
# collection resume without duplicates; with `tines run`, set them or the run ends FAILURE
# at RecordingDone); TINES_DATASET is the folder (default ../.tines/datasets/sim_train,
# relative to this file). A probe or recording that fails skips the item (it is still
# removed).
main: collect
include: [common/acquire.yaml]
plugins: [skills]
trees:
  collect:
    Sequence:
      - TareSensor: {}
      - ForceSuccess:
          KeepRunningUntilFailure:
            Sequence:
              - SubTree: { tree: park, _autoremap: true }
              - Detect: { items: "{items}", count: "{count}", first: "{item}" }
              - Log: { message: "items on the plate", value: "{count}" }
              - SkeweringPose: { item: "{item}", pose: "{pose}", plate_z: "{plate_z}", roll: "{roll}" }
              - ForceSuccess:
                  Sequence:
                    - MoveTo: { pose: "{pose}", height: 0.05 }
                    - Servo: { pose: "{pose}", plate_z: "{plate_z}" }
                    - SubTree: { tree: probe, _autoremap: true }
                    - RecordSample:
                        image: "{image}"
                        force_window: "{force_window}"
                        pose: "{pose}"
                        peak_force: "{peak_force}"
                        dataset: "${TINES_DATASET:-../.tines/datasets/sim_train}"
                        test_fraction: 0.2
                        plate: $TINES_PLATE
                        seed: $TINES_SEED
                        label: "{label}"
                        split_out: "{split}"
                    - Log: { message: "recorded", value: "{label}" }
              - SubTree: { tree: lift, _autoremap: true }
              # The probe presses (to 1 cm or 10 N), so it can leave an item on the tines
              # and the lift carries it: the operator takes it off the fork, else off the plate.
              - Fallback:
                  - RemoveFromFork: {}
                  - RemoveItem: { pose: "{pose}" }
      # A collection whose F/T sensor died fails (and its records stop), not "plate empty".
      - SensorHealthy: {}
      # The run (plate, seed) is finished: a resumed collection skips it. A run killed
      # before this line is recorded again from its start, its partial records dropped.
      - RecordingDone: { dataset: "${TINES_DATASET:-../.tines/datasets/sim_train}", plate: $TINES_PLATE, seed: $TINES_SEED }
      - Log: { message: "plate empty", value: "done" }

  # acquire.yaml's clear_plate refers to an `attempt`; collection never skewers.
  attempt:
    AlwaysFailure: {}
