# Approach the ball from above while keeping it in view, then descend slowly.
let approach = above object by 12cm;
MoveTo approach with \visibility \speed<=0.3;
MoveTo object with \speed<=0.1 \timeout=10s;
