# yaml-language-server: $schema=../.tines/tree.schema.json
# SPANet data collection (Feng et al. 2019): for every item of the plate, crop its
# pre-contact overhead image, try ONE of the 6 primitives on it (uniformly, each equally
# often: ExplorePrimitive), and record (crop, primitive, time window) with RecordTrial. The
# outcome is the experimenter's: the world's record of the run (`--record`), joined by time
# window when training (tools/train/spanet_dataset.py). The operator then clears the item
# (off the fork, or off the plate), and the next one is tried; until Detect finds nothing,
# the operator finds nothing to clear, or 40 trials.
#
#   tools/train/collect_spanet.sh 0 29      # train_a / train_b, seeds 0-29
#
# Records go to ../.tines/datasets/sim_spanet (relative to this file; git-ignored), a whole
# run to train or test (80/20). TINES_PLATE / TINES_SEED / TINES_RUN label the manifest
# lines and seed the exploration (trees cannot read the config's flags); the script sets
# them and points `--record` at experimenter/$TINES_RUN.jsonl inside the dataset.
main: collect_spanet
include: [common/acquire.yaml]
plugins: [skills]
trees:
  collect_spanet:
    Sequence:
      - TareSensor: {}
      - ForceSuccess:
          Repeat:
            num_cycles: 40
            child:
              Sequence:
                - SubTree: { tree: park, _autoremap: true }
                - Detect: { items: "{items}", count: "{count}", first: "{item}" }
                - Log: { message: "items on the plate", value: "{count}" }
                - ItemCrop: { item: "{item}", image: "{item_image}", time: "{trial_start}" }
                - ExplorePrimitive: { plate: $TINES_PLATE, seed: $TINES_SEED, primitive: "{primitive}" }
                - ForceSuccess:
                    Sequence:
                      - SubTree: { tree: prepare, _autoremap: true }
                      # The trial: once the fork has moved to the item, whatever happens is
                      # recorded (a skewer stopped by the force limit is a trial too).
                      - ForceSuccess:
                          Sequence:
                            - Log: { message: "trial", value: "{primitive}" }
                            - Skewer: { pose: "{pose}", plate_z: "{plate_z}", primitive: "{primitive}" }
                            - Scoop: {}
                      - SubTree: { tree: lift, _autoremap: true }
                      - RecordTrial:
                          image: "{item_image}"
                          primitive: "{primitive}"
                          since: "{trial_start}"
                          item: "{item}"
                          pose: "{pose}"
                          dataset: ../.tines/datasets/sim_spanet
                          test_fraction: 0.2
                          plate: $TINES_PLATE
                          seed: $TINES_SEED
                          run: $TINES_RUN
                - SubTree: { tree: lift, _autoremap: true }
                # The operator clears the item: off the fork if it is there, else off the
                # plate where it was tried. Finding nothing at either means the fork went
                # where no item was (a detection spanning bare plate, an item that rolled
                # away): the plate ends there rather than trying the same spot again.
                - Fallback:
                    - RemoveFromFork: {}
                    - RemoveItem: { pose: "{pose}" }
      - Log: { message: "plate empty", value: "done" }

  # acquire.yaml's clear_plate refers to an `attempt`; collection does not use it.
  attempt:
    AlwaysFailure: {}
