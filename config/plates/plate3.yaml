# Paper plate 3 (seen look-alikes): raw and boiled butternut squash
name: plate3
description: "Paper plate 3 (seen look-alikes): raw and boiled butternut squash"
items: 10
foods:
  - {food: raw_butternut_squash, count: 5}
  - {food: boiled_butternut_squash, count: 5}
