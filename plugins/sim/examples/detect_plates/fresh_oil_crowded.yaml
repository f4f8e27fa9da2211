# Composed for the detection measurement (not a shipped plate): oily, very crowded.
name: fresh_oil_crowded
description: "Oily and crowded: grape, avocado, canned peach, raw yam, honeydew, dumpling"
items: 16
foods:
  - {food: grape, weight: 1}
  - {food: avocado, weight: 1}
  - {food: canned_peach, weight: 1}
  - {food: raw_yam, weight: 1}
  - {food: honeydew, weight: 1}
  - {food: dumpling, weight: 1}
modifier: oil
