"""The experiment framework: scenarios run through the real nodes (or offline), their bags
analysed, plotted and pictured; the demo and the thesis' chapter 6 experiments."""
