# Fresh plate (not one of the paper's; composed from config/foods.yaml, see README.md):
# banana slices (5.5 +- 1.5 mm: the thin ones read hard, Sec. 4.1) with raw and boiled carrot
name: fresh_thin_banana
description: "fresh: banana slices with raw and boiled carrot"
items: 10
foods:
  - {food: banana, count: 5}
  - {food: raw_carrot, count: 3}
  - {food: boiled_carrot, count: 2}
