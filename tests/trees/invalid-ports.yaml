# expect: 10:11: Main: Sequence[0]/Retry[0]: `Retry` needs port `num_attempts`
# expect: 10:19: Main: Sequence[0]/Retry[0]: `Retry` has no port `num_atempts` (did you mean `num_attempts`?)
# expect: 11:19: Main: Sequence[0]/Sleep[1]: port `seconds`: expected float, found string
# expect: 12:27: Main: Sequence[0]/SetBlackboard[2]: `$payload` is read here but nothing provides it
# expect: 13:37: Main: Sequence[0]/SetBlackboard[3]: port `output_key` is an output
trees:
  Main:
    root:
      Sequence:
        - Retry: {num_atempts: 3, child: AlwaysSuccess}
        - Sleep: {seconds: later}
        - SetBlackboard: {value: $payload, output_key: $out}
        - SetBlackboard: {value: 1, output_key: plain}
