"""The terminal app (Textual) of `easyq run`, `easyq replay` and `easyq study`: `app.make_app`, `app.make_study_app`."""
