# yaml-language-server: $schema=cairn.schema.json
# Builds the wall of the wall plan, stone by stone in plan order: each is placed or given up
# with the reason (PlaceStone), and the build goes on until no stone is left; then the arm
# parks. Should the driver go away (killed, restarted from its snapshot), the running skill
# is halted at once; when the driver is back, the site is found out afresh (what the jaws
# hold set down, a scan, every stone looked for where it was believed) and the build goes on.
# Run: cairn run trees/build_wall.yaml
main: BuildWall
include: [place_stone.yaml]
trees:
  BuildWall:
    root:
      Sequence:
        # Repeat ends when NextStone finds no stone left: that failure is the loop's end.
        - ForceSuccess:
            child:
              Repeat:
                num_cycles: -1
                child:
                  Sequence:
                    - NextStone: {stone: $stone}
                    - Fallback:
                        - ReactiveSequence:
                            name: while_the_driver_is_there
                            children:
                              - DriverAlive
                              - ForceSuccess:
                                  child:
                                    SubTree: {tree: PlaceStone, stone: $stone}
                        - Sequence:
                            name: after_a_driver_restart
                            children:
                              - WaitForDriver: {timeout: 600}
                              - Recover
        - Park
