MoveTo thing;
