MovTo object;
