"""The bundled sample: a pair of SO-101 arms simulated in MuJoCo, written as a LeRobot v3 dataset."""
