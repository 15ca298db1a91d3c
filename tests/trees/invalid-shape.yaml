# expect: 6:11: Main: Sequence[0]: a node is a mapping with one key, its type; found 2 keys (TestAction, results)
trees:
  Main:
    root:
      Sequence:
        - TestAction:
          results: [success]
