# yaml-language-server: $schema=../.tines/tree.schema.json
# Smoke test of the simulated cell: for each detected item, move the fork above it, probe it
# and print the force window (the first 26 ms of contact, as in the paper).
#
#   tines run trees/sim_smoke.yaml --config config/sim.yaml --simulated-time [--plate ...] [--seed N]
#
# Needs the skills plugin (Detect, SkeweringPose, MoveTo, Probe), being written; the sim
# plugin serves the robot, cameras and F/T sensor it uses. Port names follow the skills
# plugin's draft and may still change.
plugins: [sim, skills]
main: smoke
trees:
  smoke:
    Sequence:
      - Detect: { items: "{items}" }
      - Loop:
          queue: "{items}"
          value: "{item}"
          child:
            Sequence:
              - SkeweringPose: { item: "{item}", pose: "{pose}" }
              - MoveTo: { pose: "{pose}" }
              - Probe: { pose: "{pose}", force_window: "{forces}", image: "{image}" }
              - Log: { message: "force window", value: "{forces}" }
