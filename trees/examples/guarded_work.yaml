# yaml-language-server: $schema=../cairn.schema.json
# A reactive guard over long work with a timeout, and a fallback when it does not finish.
# Try: cairn tick trees/examples/guarded_work.yaml --trace -
main: GuardedWork
trees:
  GuardedWork:
    outputs: {outcome: string}
    root:
      Fallback:
        - ReactiveSequence:
            name: guarded
            children:
              - TestCondition: {name: safe, results: [success, success, success, failure]}
              - Timeout:
                  seconds: 1.0
                  child:
                    SubTree: {tree: Work, outcome: $outcome}
        - SetBlackboard: {value: aborted, output_key: $outcome}
  Work:
    outputs: {outcome: string}
    root:
      Sequence:
        - TestAction: {results: [running, running, running, running, success]}
        - SetBlackboard: {value: done, output_key: $outcome}
