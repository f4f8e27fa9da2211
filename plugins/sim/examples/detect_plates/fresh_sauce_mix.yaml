# Composed for the detection measurement (not a shipped plate): mixed foods in sauce.
name: fresh_sauce_mix
description: "Mixed foods in soy sauce: kiwi, celery, cheddar, boiled broccoli, dragonfruit"
items: 12
foods:
  - {food: kiwi, weight: 1}
  - {food: celery, weight: 1}
  - {food: cheddar, weight: 1}
  - {food: boiled_broccoli, weight: 1}
  - {food: dragonfruit, weight: 1}
modifier: sauce
