# Offsets from the located object, a custom visibility margin and a nominal statement.
MoveTo object + (0, 0, 15cm) with \visibility(margin=10px, uncertainty=6px);
MoveTo above object by 5cm with \nominal \accel<=1m/s^2;
