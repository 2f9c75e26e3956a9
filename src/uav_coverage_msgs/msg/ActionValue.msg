# The value a decision-maker gives one candidate move.

int32 x          # [grid cell, map frame] candidate cell column
int32 y          # [grid cell, map frame] candidate cell row
float32 score    # [Q, 0..100] higher is better; NaN never sent
string reason    # [-] short free text from the teacher or planner; may be empty
