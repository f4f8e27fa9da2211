# Paper plate 2 (unseen fruit): pineapple, mango, dragonfruit, cantaloupe, honeydew, pear
name: plate2
description: "Paper plate 2 (unseen fruit): pineapple, mango, dragonfruit, cantaloupe, honeydew, pear"
items: 10
foods:
  - {food: pineapple, weight: 1}
  - {food: mango, weight: 1}
  - {food: dragonfruit, weight: 1}
  - {food: cantaloupe, weight: 1}
  - {food: honeydew, weight: 1}
  - {food: pear, weight: 1}
