"""The PTZ gymnasium env, COMPRF reward, training, baselines, logging and the CLI."""
