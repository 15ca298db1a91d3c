main: M
trees:
  M:
    inputs: {flag: bool, items: list, mode: any}
    outputs: {log: string}
    root:
      Sequence:
        - Script: {code: "log := ''; n := 0"}
        - Switch:
            variable: $mode
            cases: [a, 1]
            children: [AlwaysSuccess, {Inverter: [AlwaysFailure]}, AlwaysSuccess]
        - Loop: {items: [1, 2], value: $x, child: {ScriptCondition: {code: x > 0 && !flag || true}}}
        - LoopRange: {from: 0, to: 3, value: $i, child: {Script: {code: n = n + i}}}
        - IfThenElse: [TestCondition, AlwaysSuccess, AlwaysFailure]
        - WhileDoElse: [TestCondition, AlwaysSuccess]
        - Precondition: {if: "n >= 0", else: skipped, child: {Sleep: {seconds: 0.0}}}
        - AlwaysSuccess: {skip_if: flag, on_success: "log := log .. 's'", post: "log := log .. 'p'"}
        - Parallel: {success_count: -1, children: [AlwaysSuccess, {RunOnce: {child: AlwaysSuccess}}]}
        - Timeout: {seconds: 1, child: {Delay: {seconds: 0.0, child: AlwaysSuccess}}}
        - SubTree: {tree: S, v: 3}
  S:
    inputs: {v: int}
    root:
      Repeat: {num_cycles: $v, child: {KeepRunningUntilFailure: [TestAction: {results: [failure]}]}}
