"""One module per paper figure: run(params) -> dict, plot(result, out_dir) -> paths."""
FIGURES = ("fig1", "fig2", "fig3", "fig4", "fig5", "fig5u", "figS1", "sickle", "walled")


def get(name: str):
    """The experiment module of a figure."""
    import importlib

    from softprop.errors import ParameterError, did_you_mean

    if name not in FIGURES:
        raise ParameterError("NAME", f"must be one of {', '.join(FIGURES)}, got {name!r}" + did_you_mean(name, FIGURES))
    return importlib.import_module(f"softprop.apps.experiments.{name}")
