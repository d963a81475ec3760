"""Simulators with the Gymnasium API, and the dataset descriptions that generic code uses.

`envs.task` defines what a dataset description and a simulator offer; `envs.registry`
names the concrete ones (`dataset_description("blockpush")`). Each simulator lives in
its own subpackage, which only the registry imports.
"""
