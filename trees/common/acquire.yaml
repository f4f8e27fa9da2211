# yaml-language-server: $schema=../../.tines/tree.schema.json
# Shared pieces of the bite-acquisition trees (HapticVisualNet pipeline, Sundaresan et al.,
# CoRL 2022). Each strategy file includes this one and defines `attempt`: one skewering
# attempt on the item in {item}. Entries shared through _autoremap: item (detection list),
# pose (skewering pose), plate_z, force_window, image, primitive.
trees:
  # Until Detect sees an empty plate: detect, take the largest item, up to 3 attempts on
  # it, then the operator removes it by hand (the paper's protocol).
  #
  # SUCCESS only when the last Detect saw the plate and no food on it (it writes count 0
  # and fails). Anything else that ends the loop fails the tree, with food left: a removal
  # that finds nothing under the pose ("operator could not remove the item: ..."), a
  # Detect that sees no plate (it writes no count), a failed park. The reason is the
  # failing node's, in the trace; the last Log names the items still seen.
  clear_plate:
    Sequence:
      - TareSensor: {}
      - ForceSuccess:
          KeepRunningUntilFailure:
            Sequence:
              - SubTree: { tree: park, _autoremap: true }
              - Detect: { items: "{items}", count: "{count}", first: "{item}" }
              - Log: { message: "items on the plate", value: "{count}" }
              - Fallback:
                  - RetryUntilSuccessful:
                      num_attempts: 3
                      child:
                        SubTree: { tree: attempt_logged, _autoremap: true }
                  - Sequence:
                      # Attempts that a dead sensor failed do not count against the item.
                      - SensorHealthy: {}
                      - SubTree: { tree: remove_by_hand, _autoremap: true }
      # The loop ends on any failure, an empty plate or a dead sensor (every guarded move is
      # then refused): a run whose F/T sensor died fails here, with the reason.
      - SensorHealthy: {}
      - Fallback:
          - Compare: { a: "{count}", op: equal, b: 0 }
          - Sequence:
              - Log: { message: "stopped with food on the plate; items last detected", value: "{count}" }
              - AlwaysFailure: {}
      - Log: { message: "plate empty", value: "done" }

  # After 3 failed attempts the operator removes the item by hand. The fork parks first
  # (out of the camera's view), and the item's pose is measured again, since a failed
  # attempt may have pushed it (or a frozen item skated away: then the item nearest
  # where it was is taken, as the operator would); if none is seen, the last pose is used. An
  # item that hangs on the fork after a failed scoop is not on the plate: the operator
  # takes it off the fork instead. A removal that finds nothing on the plate there nor on
  # the fork fails, and with it the tree.
  remove_by_hand:
    Sequence:
      - Log: { message: "3 attempts failed; operator removes the item", value: "{item}" }
      - SubTree: { tree: park, _autoremap: true }
      - ForceSuccess:
          SkeweringPose: { item: "{item}", pose: "{pose}", plate_z: "{plate_z}", roll: "{roll}", search_px: 400.0 }
      - Fallback:
          - RemoveItem: { pose: "{pose}" }
          - Sequence:
              - Log: { message: "nothing on the plate there; the operator clears the fork", value: "{pose}" }
              - RemoveFromFork: {}

  # Lift off whatever was last worked on, and park the fork beside the plate, out of the
  # overhead camera's view of the food. The first lift has no pose yet and is skipped.
  park:
    Sequence:
      - ForceSuccess:
          MoveTo: { pose: "{pose}", height: 0.08, speed: 0.1 }
      - MoveTo: { pose: [0.32, 0.22, 0.15, 0, 0, 0, 1], height: 0.0, speed: 0.2 }

  # The `name:`s are what `tines eval` and `tines inspect` read an attempt's start and
  # outcome from (tools/eval's Anchors), with the entries item, p_vertical, p_angled,
  # primitive, force_window and stopped_by; the Log messages are for people only.
  attempt_logged:
    Fallback:
      - Sequence:
          - Log: { name: attempt_begins, message: "attempt on item", value: "{item}" }
          - SubTree: { tree: attempt, _autoremap: true }
          - Log: { name: attempt_acquired, message: "outcome", value: "acquired" }
      - Sequence:
          - Log: { name: attempt_failed, message: "outcome", value: "failed" }
          - SubTree: { tree: lift, _autoremap: true }
          - AlwaysFailure: {}

  lift:
    ForceSuccess:
      MoveTo: { pose: "{pose}", height: 0.08, speed: 0.1 }

  # Perception and probing: skewering pose, above the item, servo, probe.
  prepare:
    Sequence:
      - SkeweringPose: { item: "{item}", pose: "{pose}", plate_z: "{plate_z}", roll: "{roll}" }
      - MoveTo: { pose: "{pose}", height: 0.05 }
      - Servo: { pose: "{pose}", plate_z: "{plate_z}" }

  probe:
    Sequence:
      - Probe: { pose: "{pose}", force_window: "{force_window}", image: "{image}", contact_z: "{contact_z}", peak_force: "{peak_force}" }
      # The 26 force magnitudes go to the trace, for `tines eval`'s force-curve plots.
      - Log: { message: "force window", value: "{force_window}" }

  # Skewer with {primitive}, scoop, judge after 5 s, and hand the bite over.
  execute:
    Sequence:
      - Log: { message: "decision", value: "{primitive}" }
      - Skewer: { pose: "{pose}", plate_z: "{plate_z}", primitive: "{primitive}", stopped_by: "{stopped_by}" }
      - Log: { message: "skewer stopped by", value: "{stopped_by}" }
      - Scoop: {}
      - OnFork: { fraction: "{on_fork_fraction}" }
      - RemoveFromFork: {}
