# Fresh plate (not one of the paper's; composed from config/foods.yaml, see README.md):
# raw and boiled broccoli florets with boiled carrot
name: fresh_florets
description: "fresh: raw and boiled florets, boiled carrot"
items: 10
foods:
  - {food: raw_broccoli, count: 4}
  - {food: boiled_broccoli, count: 4}
  - {food: boiled_carrot, count: 2}
