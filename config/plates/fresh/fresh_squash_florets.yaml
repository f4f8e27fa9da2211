# Fresh plate (not one of the paper's; composed from config/foods.yaml, see README.md):
# both look-alike pairs, raw and boiled butternut squash with raw and boiled florets
name: fresh_squash_florets
description: "fresh: raw and boiled squash with raw and boiled florets"
items: 10
foods:
  - {food: raw_butternut_squash, count: 3}
  - {food: boiled_butternut_squash, count: 3}
  - {food: raw_broccoli, count: 2}
  - {food: boiled_broccoli, count: 2}
