# yaml-language-server: $schema=cairn.schema.json
# Places one stone of the wall plan, the way the paper's machine did: scan and localize it;
# plan grasps for its desired pose and take the best, or turn it over in the flipping zone
# first when no grasp is free at both ends; grasp, refine the grasp in hand on the swing,
# place, and check the placement. On a slip or a failed placement the stone is lowered,
# released and localized again, and the next-ranked grasp is taken (three tries); then the
# whole is scanned, localized and planned again, twice; then the stone is given up with the
# reason (a stone that was not found is first put behind the others once).
main: PlaceStone
include: [reorient.yaml]
trees:
  PlaceStone:
    inputs: {stone: string}
    root:
      Fallback:
        - Sequence:
            name: place
            children:
              - SetBlackboard: {value: none, output_key: $why}
              # Each plan from a fresh scan: after a failed attempt the stone and what lies
              # around it may have moved (a grasp that closed on nothing drops the belief).
              # Three plans: a stone that slipped out and rolled away after a first plan
              # failed on the way to the flipping zone was given up with every grasp of the
              # second blocked where it lay.
              - RetryUntilSuccessful:
                  name: replan
                  num_attempts: 3
                  child:
                    Sequence:
                      - Scan: {error: $why}
                      - Localize: {stone: $stone, error: $why}
                      - Fallback:
                          name: direct_or_reorient
                          children:
                            - PlanGrasp: {stone: $stone, grasps: $grasps, error: $why}
                            - Sequence:
                                - SubTree: {tree: ReorientStone, stone: $stone, error: $why}
                                - PlanGrasp: {stone: $stone, grasps: $grasps, error: $why}
                      - SubTree: {tree: GraspAndPlace, stone: $stone, grasps: $grasps, error: $why}
        # Not found (not yet seen in the dump, or lost after a failed grasp): once, the stone
        # goes behind the others still waiting; moving them may uncover it.
        - Defer: {stone: $stone, reason: $why}
        - Sequence:
            name: give_up
            children:
              - ForceSuccess: {child: Park}
              - MarkFailed: {stone: $stone, reason: $why}
              - AlwaysFailure

  # Grasp by the ranked grasps in turn until the stone is placed.
  GraspAndPlace:
    inputs: {stone: string, grasps: Grasps}
    outputs: {error: string}
    root:
      RetryUntilSuccessful:
        name: regrasp
        num_attempts: 3
        child:
          Fallback:
            - Sequence:
                name: grasp_and_place
                children:
                  - HasCollisionFreeGrasp: {grasps: $grasps}
                  - ExecuteGrasp: {grasps: $grasps, error: $error}
                  # While the stone is carried, a slip halts the motion at once (not while it
                  # is set down: there its weight goes onto the wall).
                  - ReactiveSequence:
                      name: carry
                      children:
                        - Inverter: {child: {DetectSlip: {error: $error}}}
                        - Sequence:
                            - InHandRefine: {error: $error}
                            - Carry: {error: $error}
                  - Place: {error: $error}
                  - IsPlaced: {stone: $stone, error: $error}
            - Sequence:
                name: recover
                children:
                  - RelocalizeAfterSlip: {stone: $stone, error: $error}
                  - NextGrasp: {grasps: $grasps}
                  - AlwaysFailure
