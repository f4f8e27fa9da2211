# Training plate for dataset collection (trees/collect.yaml, tools/train/collect.sh): training foods B: grape, cheddar, celery; boiled broccoli, zucchini, butternut squash, avocado, mozzarella.
# The sim places each listed food once before drawing the rest by weight, so the paper's 16
# training foods (Sec. 3.5) are split over train_a and train_b, 8 foods each, to appear on
# every plate. Hard foods are annotated vertical, soft ones angled.
name: train_b
description: "training foods B: grape, cheddar, celery; boiled broccoli, zucchini, butternut squash, avocado, mozzarella"
items: 10
foods:
  - {food: grape, weight: 1}
  - {food: cheddar, weight: 1}
  - {food: celery, weight: 1}
  - {food: boiled_broccoli, weight: 1}
  - {food: boiled_zucchini, weight: 1}
  - {food: boiled_butternut_squash, weight: 1}
  - {food: avocado, weight: 1}
  - {food: mozzarella, weight: 1}
