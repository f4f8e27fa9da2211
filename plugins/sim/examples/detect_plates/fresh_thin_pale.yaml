# Composed for the detection measurement (not a shipped plate): thin and pale items, crowded.
name: fresh_thin_pale
description: "Thin and pale, crowded: banana, snow pea, mozzarella, silken tofu, pasta"
items: 14
foods:
  - {food: banana, weight: 2}
  - {food: snow_pea, weight: 2}
  - {food: mozzarella, weight: 1}
  - {food: silken_tofu, weight: 1}
  - {food: pasta, weight: 1}
