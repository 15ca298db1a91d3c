# A subtree from an included file, with remapped and autoremapped ports.
main: Main
include: [valid-lib.yaml]
trees:
  Main:
    outputs: {count: int, done: bool}
    root:
      Sequence:
        - SetBlackboard: {value: 3, output_key: $count}
        - SubTree: {tree: Wait, seconds: 0.1, done: $done}
        - SubTree: {tree: Count, autoremap: true}
