# Paper plate 5 (unseen): pasta, dumpling, boiled and raw yam / sweet potato
name: plate5
description: "Paper plate 5 (unseen): pasta, dumpling, boiled and raw yam / sweet potato"
items: 10
foods:
  - {food: pasta, weight: 1}
  - {food: dumpling, weight: 1}
  - {food: boiled_yam, weight: 1}
  - {food: raw_yam, weight: 1}
  - {food: boiled_sweet_potato, weight: 1}
  - {food: raw_sweet_potato, weight: 1}
