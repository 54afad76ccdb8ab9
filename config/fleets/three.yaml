description: >
  Three bicycles side by side, 4 m apart (REP 103 signs, as odom: positive y is to the left
  of bike0, so bike1 is 4 m to its left and bike2 4 m to its right): bike0 rides the
  paper's run, bike1 the speed change, bike2 the paper's run from a lean of 0.05 rad (about
  3 degrees) that its LQR must catch.
bicycles:
  - scenario: ../scenarios/paper.yaml
  - scenario: ../scenarios/speed_change.yaml
    initial: {y: 4.0}
  - scenario: ../scenarios/paper.yaml
    initial: {y: -4.0, lean: 0.05}
