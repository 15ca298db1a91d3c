# yaml-language-server: $schema=cairn.schema.json
# Turns a stone over (the paper's Section IV) when no grasp is free at both the pick and the
# desired pose: carry it to the flipping zone beside the chassis, grasp it in the middle plane
# of its two ground planes, lift, turn and set it down in the intermediate pose found by
# settling, then scan and localize it there for the placement grasp.
main: ReorientStone
trees:
  ReorientStone:
    inputs: {stone: string}
    outputs: {error: string}
    root:
      Sequence:
        - PlanReorientation: {stone: $stone, reorientation: $plan, error: $error}
        - MoveToFlippingZone: {reorientation: $plan, error: $error}
        - Reorient: {reorientation: $plan, error: $error}
        - Scan: {error: $error}
        - Localize: {stone: $stone, error: $error}
