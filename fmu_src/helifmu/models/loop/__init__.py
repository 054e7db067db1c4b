"""The HelicopterLoop: the closed loop (Controller, Helicopter, References) as one native FMU,
its table composed from the three models' tables, its ``model.h`` writer composing their C
(``model_h.py``), its C hooks (``loop.h``) and documentation sections."""
