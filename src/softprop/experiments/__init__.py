"""One module per paper figure: run(params) -> dict, plot(result)."""
