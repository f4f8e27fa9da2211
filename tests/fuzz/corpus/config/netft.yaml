# A real ATI Net F/T as the force/torque sensor (issue 8). Use it in place of the
# simulated sensor by pointing `ft` at this driver; trees do not change.
#
#   tines run trees/... --config config/netft.yaml
#
# Everything below `config:` is the driver's NetFtConfig (plugins/netft/src/config.rs):
#   address            the box, "IP" or "IP:port" (RDT port 49152 when omitted)
#   counts_per_force   counts per N, from the box's netftapi2.xml (cfgcpf)
#   counts_per_torque  counts per N·m (cfgcpt)
#   stall_timeout      silence after which the sensor reads as stale ("100ms")
#   start_retries      start-streaming requests re-sent while no data arrives
#   http_calibration   read cfgcpf/cfgcpt from the box over HTTP instead
plugins: [netft]
services:
  ft:
    type: NetFt
    config:
      address: "192.168.1.1"
      counts_per_force: 1000000
      counts_per_torque: 1000000
      stall_timeout: "100ms"
