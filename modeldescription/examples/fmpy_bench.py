"""Time fmpy reading + validating field-block model descriptions (57,600 variables)."""
import sys, time
from fmpy import read_model_description
from fmpy.validation import validate_model_description

for path in [a for a in sys.argv[1:] if not a.startswith('--')]:
    t0 = time.perf_counter()
    md = read_model_description(path, validate=False)
    t_read = time.perf_counter() - t0
    t0 = time.perf_counter()
    md2 = read_model_description(path, validate=True)  # schema + default checks
    t_read_val = time.perf_counter() - t0
    t0 = time.perf_counter()
    problems = validate_model_description(md, validate_variable_names=False, validate_model_structure=True)
    t_struct = time.perf_counter() - t0
    t0 = time.perf_counter()
    if "structured" in path and "--skip-structured-names" in sys.argv:
        problems_n = []
        t_names = float("nan")
    else:
        problems_n = validate_model_description(md, validate_variable_names=True, validate_model_structure=False)
        t_names = time.perf_counter() - t0
    print(f"{path}: vars={len(md.modelVariables)} read(no validate)={t_read:.2f}s "
          f"read(validate=True)={t_read_val:.2f}s +model_structure={t_struct:.2f}s "
          f"+variable_names={t_names:.2f}s problems={len(problems)}/{len(problems_n)}"
          + (f" first: {(problems + problems_n)[0][:150]}" if problems or problems_n else ""), flush=True)
