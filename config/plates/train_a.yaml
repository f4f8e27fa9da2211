# Training plate for dataset collection (trees/collect.yaml, tools/train/collect.sh): training foods A: raw carrot, broccoli, zucchini, butternut squash; banana, kiwi, ripe mango, boiled carrot.
# The sim places each listed food once before drawing the rest by weight, so the paper's 16
# training foods (Sec. 3.5) are split over train_a and train_b, 8 foods each, to appear on
# every plate. Hard foods are annotated vertical, soft ones angled.
name: train_a
description: "training foods A: raw carrot, broccoli, zucchini, butternut squash; banana, kiwi, ripe mango, boiled carrot"
items: 10
foods:
  - {food: raw_carrot, weight: 1}
  - {food: raw_broccoli, weight: 1}
  - {food: raw_zucchini, weight: 1}
  - {food: raw_butternut_squash, weight: 1}
  - {food: banana, weight: 1}
  - {food: kiwi, weight: 1}
  - {food: ripe_mango, weight: 1}
  - {food: boiled_carrot, weight: 1}
