"""The screens: `easyq run` (question, finish, help), `easyq replay` (replay) and `easyq study`
(ranking, study_question, final; shared parts in study_base). None imports the app: they post
messages (`tui.messages`) and read the app through `tui.protocols.AppView`."""
