# A guarded, retried action and a short sleep.
main: Main
trees:
  Main:
    root:
      Sequence:
        name: main
        children:
          - TestCondition: {results: [success]}
          - RetryUntilSuccessful:
              num_attempts: 3
              child:
                TestAction: {results: [running, failure, success]}
          - Sleep: {seconds: 0.05}
