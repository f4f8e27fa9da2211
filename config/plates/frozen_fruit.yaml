# Stress test: frozen mango, pineapple and strawberry (slips while probing)
name: frozen_fruit
description: "Stress test: frozen mango, pineapple and strawberry (slips while probing)"
items: 10
foods:
  - {food: frozen_mango, weight: 1}
  - {food: frozen_pineapple, weight: 1}
  - {food: frozen_strawberry, weight: 1}
