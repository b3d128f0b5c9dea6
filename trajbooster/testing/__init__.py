"""The contract-test kit every TrajBooster plugin runs (first-party and third-party)."""
