# The metrics recorder: online ISE / ISCI, published on `metrics`, summary at the end.
/**/metrics_recorder:
  ros__parameters:
    summary_path: ''               # JSON summary written at shutdown; '' writes none
    publish_period_s: 0.1          # sim time between `metrics` messages
    reference_stream: true         # wait for the trajectory generator's reference of each stamp
