# expect: 9:13: Main: main/AlwaysSucess[0]: unknown node type `AlwaysSucess` (did you mean `AlwaysSuccess`?)
# expect: 10:13: Main: main/Sequnce[1]: unknown node type `Sequnce` (did you mean `Sequence`?)
trees:
  Main:
    root:
      Sequence:
        name: main
        children:
          - AlwaysSucess
          - Sequnce: [AlwaysSuccess]
