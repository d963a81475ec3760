"""Franka Kitchen (gymnasium-robotics' `FrankaKitchen-v1`): the env wrapper, an arm controller
and a scripted seven-task play agent (`env`, `control`, `play_agent`, `collect`), scored in
`metrics` and described for the stages in `description`."""
