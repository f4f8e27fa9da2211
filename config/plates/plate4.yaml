# Paper plate 4 (seen): raw broccoli florets
name: plate4
description: "Paper plate 4 (seen): raw broccoli florets"
items: 10
foods:
  - {food: raw_broccoli, count: 10}
