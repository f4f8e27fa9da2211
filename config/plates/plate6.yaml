# Paper plate 6 (unseen): ice-cream mochi, snow peas, canned peaches
name: plate6
description: "Paper plate 6 (unseen): ice-cream mochi, snow peas, canned peaches"
items: 10
foods:
  - {food: ice_cream_mochi, weight: 1}
  - {food: snow_pea, weight: 1}
  - {food: canned_peach, weight: 1}
