# Stress test: sauteed vegetables and tofu (clutter, oil)
name: sauteed
description: "Stress test: sauteed vegetables and tofu (clutter, oil)"
items: 12
foods:
  - {food: sauteed_carrot, weight: 1}
  - {food: sauteed_broccoli, weight: 1}
  - {food: sauteed_zucchini, weight: 1}
  - {food: firm_tofu, weight: 1}
  - {food: silken_tofu, weight: 1}
modifier: oil
