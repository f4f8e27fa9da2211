# Stress test: sauteed vegetables and tofu with soy sauce
name: sauteed_soy
description: "Stress test: sauteed vegetables and tofu with soy sauce"
items: 12
foods:
  - {food: sauteed_carrot, weight: 1}
  - {food: sauteed_broccoli, weight: 1}
  - {food: sauteed_zucchini, weight: 1}
  - {food: firm_tofu, weight: 1}
  - {food: silken_tofu, weight: 1}
modifier: sauce
