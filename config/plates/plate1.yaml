# Paper plate 1 (seen): banana, broccoli, zucchini, carrot, grapes, raw cucumber
name: plate1
description: "Paper plate 1 (seen): banana, broccoli, zucchini, carrot, grapes, raw cucumber"
items: 10
foods:
  - {food: banana, weight: 1}
  - {food: raw_broccoli, weight: 1}
  - {food: raw_zucchini, weight: 1}
  - {food: raw_carrot, weight: 1}
  - {food: grape, weight: 1}
  - {food: raw_cucumber, weight: 1}
