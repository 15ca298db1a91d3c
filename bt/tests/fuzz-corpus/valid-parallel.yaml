trees:
  Watch:
    root:
      Timeout:
        seconds: 2.0
        child:
          Parallel:
            success_count: 1
            children:
              - TestAction: {results: [running, running, success]}
              - ReactiveFallback:
                  - TestCondition: {results: [failure]}
                  - TestAction: {results: [running]}
