"""Kedro datasets for the project's own on-disk formats, one module per kind of thing stored,
so a stage that reads recordings does not import the policy code (and DVC reruns it only
when what it imports changes). Each writes atomically; the catalog names them by module
(`cbet_pipeline.datasets.policy.PolicyDataset`)."""
