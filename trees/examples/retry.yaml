# yaml-language-server: $schema=../cairn.schema.json
# A condition guards a flaky action that is retried, then a short sleep.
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
                TestAction: {results: [running, failure, running, success]}
          - Sleep: {seconds: 0.05}
