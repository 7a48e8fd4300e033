# Ascension MiniBird / Flock of Birds session settings (lapnav track --config).
minibird:
  baud: 115200            # must match the bird's DIP switches
  birds: 1                # FBB addresses 1..N; more than one uses group mode
  format: position_quaternion  # position, angles, matrix, position_angles, position_matrix, quaternion
  stream: true            # false: POINT mode, one request per sample
  rts_reset_ms: 1000
  wake_ms: 2000
