"""Running work units (layouts) in parallel and resumably: engines and the atomic unit store."""
