#pragma once
// Stands for the smoother header in this fixture tree.
