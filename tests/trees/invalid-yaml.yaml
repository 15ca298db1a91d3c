# expect: 6:33: mismatched bracket
trees:
  Main:
    root:
      Sequence:
        - TestAction: {results: [running, success}
