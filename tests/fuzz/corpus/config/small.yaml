plugin_path: [../target/debug, "x"]
plugins: [sim, {name: skills, sha256: "0000000000000000000000000000000000000000000000000000000000000000"}]
engine: {tick_deadline_s: 2.5}
services:
  world: {type: SimWorld, config: {seed: 3, sim: {physics_hz: 1000, overhead: {width: 64, height: 48}}}}
  robot: {type: SimRobot, config: {world: world}}
flags:
  seed: services.world.config.seed
