# Fresh plate (not one of the paper's; composed from config/foods.yaml, see README.md):
# unseen foods only
name: fresh_unseen
description: "fresh: unseen mix"
items: 10
foods:
  - {food: pineapple, count: 2}
  - {food: dumpling, count: 2}
  - {food: raw_cucumber, count: 2}
  - {food: canned_peach, count: 2}
  - {food: raw_sweet_potato, count: 1}
  - {food: boiled_yam, count: 1}
