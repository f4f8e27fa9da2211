# yaml-language-server: $schema=../.tines/tree.schema.json
# A demo of the engine's built-in nodes: count down a list of items, retrying a flaky
# step, with a Timeout guarding a slow one. Runs with no plugins:
#   tines run trees/demo.yaml --simulated-time
main: demo
include: [common/countdown.yaml]
trees:
  demo:
    Sequence:
      - SetBlackboard: { value: [plate, fork, mouth], output_key: "{stops}" }
      - SetBlackboard: { value: 0, output_key: "{visited}" }
      - Loop:
          queue: "{stops}"
          value: "{stop}"
          child:
            SubTree: { tree: visit, where: "{stop}" }
      - Timeout:
          msec: 500
          child:
            Sleep: { msec: 200 }
      - Log: { message: "demo finished" }
