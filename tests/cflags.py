"""The compiler flags every generated C file must build clean with (tests/test_codegen_c.py,
tests/test_estimator.py)."""

STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-Wshadow", "-Wconversion",
          "-Wstrict-prototypes", "-Wmissing-prototypes", "-Wcast-qual", "-Wundef"]


def single(name: str) -> list[str]:
    """The single-precision switch of a generated controller and the warnings that police it.

    Parameters
    ----------
    name : str
        The controller's name.

    Returns
    -------
    list of str
    """
    return [f"-D{name.upper()}_SINGLE", "-Wdouble-promotion", "-Wfloat-conversion"]


SANITIZE = ["-std=c99", "-O1", "-g", "-fsanitize=address,undefined,float-divide-by-zero", "-fno-sanitize-recover=all",
            "-fno-omit-frame-pointer"]
