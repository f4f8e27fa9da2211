main: t
trees:
  t:
    Fallback:
      - Sequence: [AlwaysFailure: {}, Sleep: {msec: 1}]
      - Retry: {num_attempts: 3, child: {SubTree: {tree: u, x: "{item}"}}}
      - Parallel: {success_count: 1, failure_count: 1, children: [AlwaysSuccess: {}, Inverter: {AlwaysFailure: {}}]}
  u:
    Sequence:
      - SetBlackboard: {value: [1, 2.5, "a", true, ~], output_key: "{list}"}
      - Loop: {queue: "{list}", value: "{v}", child: {AlwaysSuccess: {}}}
      - Timeout: {msec: 10, child: {Sleep: {msec: 5}}}
