# yaml-language-server: $schema=../../.tines/tree.schema.json
# Shared subtrees for the demo.
trees:
  visit:
    Sequence:
      - Log: { message: "moving to", value: "{where}" }
      - RetryUntilSuccessful:
          num_attempts: 3
          child:
            Sleep: { msec: 100 }
