# tines config for the simulated feeding cell (tines-sim's plugin, `libtines_sim.so`).
#
#   tines run TREE --config config/sim.yaml [--plate config/plates/plate3.yaml] [--seed 4] [--record run.jsonl]
#
# Trees name services (robot, overhead_camera, wrist_camera, ft, operator, annotator), never
# drivers: a lab's config/real.yaml serves the same names from hardware drivers.
#
# Time: every sim service steps the world to the engine clock before it answers, in 1 kHz
# physics steps, so run with --simulated-time for a reproducible run (the world follows the
# tree's clock, whatever the rate).

# Libraries to load besides those a tree names. Trees of the bite-acquisition strategy will
# need `plugins: [sim, skills, learned]`; the skills and learned plugins do not exist yet, so
# only the sim is loaded here (a tree that needs them names them itself).
plugins: [sim]   # node plugins (skills, learned) are named by the trees themselves

services:
  # The simulated world; every other sim service belongs to one (`world:`, default "world").
  world:
    type: SimWorld
    config:
      # Food catalog; relative paths are resolved against this file's directory (config/).
      foods: foods.yaml
      # Plate file: which foods, how many items (--plate FILE).
      plate: plates/plate1.yaml
      # Seed of everything random: foods drawn, sizes, layout, lighting, noise, outcomes (--seed N).
      seed: 0
      # Experimenter's record: JSON lines, one per judged attempt, flushed as it happens
      # (--record FILE; a FILE that does not exist yet is relative to config/, so give an
      # absolute path or one that exists). Default: no record.
      # record: /tmp/tines-sim-record.jsonl
      # At shutdown, print a per-item summary and `items acquired / total attempts`.
      print_summary: true
      # Overrides of the simulation settings (tines_sim::SimConfig: physics_hz, ft_rate_hz,
      # ft_noise_n, cameras, plate geometry, fork drift, ...); unset fields keep their defaults.
      # sim: { ft_rate_hz: 1000 }

  # The fork robot (interface Robot): Cartesian moves of the tine-tip midpoint with roll and
  # pitch, guarded by the F/T reading at every 1 kHz physics step.
  robot:
    type: SimRobot
    config: { world: world }

  # The overhead RGB-D camera (interface Camera): RGB u8 HxWx3, depth f32 HxW in metres,
  # intrinsics, camera-to-robot in OpenCV axes.
  overhead_camera:
    type: SimCamera
    config: { world: world, camera: overhead }

  # The wrist camera on the fork mount (interface Camera), same outputs.
  wrist_camera:
    type: SimCamera
    config: { world: world, camera: wrist }

  # The wrist F/T sensor (interface ForceTorque): samples at the sensor rate, stamped on the
  # engine clock; health() is Stale when the newest sample is older than stale_after (s).
  # stop_streaming_at: T (s) injects a stalled stream from engine time T on.
  ft:
    type: SimForceTorque
    config: { world: world, stale_after: 0.1 }

  # The human operator (interface Operator): takes bites off the fork, removes items by hand.
  operator:
    type: SimOperator
    config: { world: world }

  # The annotator (interface Annotator): hard -> vertical, soft -> angled. Ground truth: for
  # recording datasets, never for perception or skills.
  annotator:
    type: SimAnnotator
    config: { world: world }

# Command-line flags this config declares, each naming the setting it overrides. A value
# naming an existing file is made absolute by the host.
flags:
  plate: services.world.config.plate
  seed: services.world.config.seed
  record: services.world.config.record
  items: services.world.config.items
