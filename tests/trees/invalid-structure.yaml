# expect: 8:7: Main: Inverter[0]: `Inverter` is a decorator and takes exactly one child, found 2
# expect: 11:7: Loop: SubTree[0]: recursive subtree: Loop → Loop
# expect: 15:17: Child: SubTree[0]: no tree named `Mian` (did you mean `Main`?)
main: Main
trees:
  Main:
    root:
      Inverter: [AlwaysSuccess, AlwaysFailure]
  Loop:
    root:
      SubTree: {tree: Loop}
  Child:
    inputs: {goal: int}
    root:
      SubTree: {tree: Mian}
