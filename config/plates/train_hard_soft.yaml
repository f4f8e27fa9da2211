# Training plate for dataset collection (trees/collect.yaml): every training food of the
# paper (Sec. 3.5), equally likely. Hard (annotated vertical): raw carrot, raw broccoli, raw
# zucchini, raw butternut squash, grape, cheddar, celery. Soft (annotated angled): banana,
# kiwi, ripe mango, boiled carrot / broccoli / zucchini / butternut squash, avocado,
# mozzarella.
# The sim places each listed food once before drawing the rest by weight, so with fewer than
# 16 items only the first foods appear: use --items 16 or more, or train_a / train_b.
name: train_hard_soft
description: "Training foods, hard and soft, equally weighted (dataset collection)"
items: 16
foods:
  - {food: raw_carrot, weight: 1}
  - {food: raw_broccoli, weight: 1}
  - {food: raw_zucchini, weight: 1}
  - {food: raw_butternut_squash, weight: 1}
  - {food: grape, weight: 1}
  - {food: cheddar, weight: 1}
  - {food: celery, weight: 1}
  - {food: banana, weight: 1}
  - {food: kiwi, weight: 1}
  - {food: ripe_mango, weight: 1}
  - {food: boiled_carrot, weight: 1}
  - {food: boiled_broccoli, weight: 1}
  - {food: boiled_zucchini, weight: 1}
  - {food: boiled_butternut_squash, weight: 1}
  - {food: avocado, weight: 1}
  - {food: mozzarella, weight: 1}
