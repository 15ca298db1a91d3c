# yaml-language-server: $schema=cairn.schema.json
# Builds the wall of the wall plan, stone by stone in plan order: each is placed or given up
# with the reason (PlaceStone), and the build goes on until no stone is left; then the arm
# parks. Run: cairn run trees/build_wall.yaml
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
                    - ForceSuccess:
                        child:
                          SubTree: {tree: PlaceStone, stone: $stone}
        - Park
