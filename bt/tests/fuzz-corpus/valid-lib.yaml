# Trees included by valid-subtree.yaml (paths are relative to the including file).
trees:
  Wait:
    inputs: {seconds: float}
    outputs: {done: bool}
    root:
      Sequence:
        - Sleep: {seconds: $seconds}
        - SetBlackboard: {value: true, output_key: $done}
  Count:
    inputs: {count: int}
    root:
      Repeat:
        num_cycles: $count
        child: {TestAction: {results: [success]}}
